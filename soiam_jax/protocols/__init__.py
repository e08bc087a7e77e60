"""The paper's experiments as declarative protocols (Sec. 5), shared by the sweep
(`--protocol exp4`), `scripts/reproduce.py`, the tests and the notebooks.

    config = protocols.get("exp4").config("quick", ["nav.moves=30"])
"""

from soiam_jax.protocols.base import MODES, Protocol
from soiam_jax.protocols.exp1 import EXP1
from soiam_jax.protocols.exp2 import EXP2
from soiam_jax.protocols.exp3 import EXP3
from soiam_jax.protocols.exp4 import EXP4, EXP4_ORACLE
from soiam_jax.protocols.guided import EXP2_TOUR, EXP3_TOUR
from soiam_jax.protocols.tour import TOUR

PROTOCOLS = {p.name: p for p in (TOUR, EXP1, EXP2, EXP3, EXP4, EXP4_ORACLE, EXP2_TOUR, EXP3_TOUR)}

__all__ = ["MODES", "PROTOCOLS", "Protocol", "get", "EXP1", "EXP2", "EXP3", "EXP4", "EXP4_ORACLE", "EXP2_TOUR", "EXP3_TOUR", "TOUR"]


def get(name: str) -> Protocol:
    """The protocol of that name; ValueError listing the known ones."""
    if name not in PROTOCOLS:
        raise ValueError(f"unknown protocol {name!r}; protocols: {', '.join(PROTOCOLS)}")
    return PROTOCOLS[name]
