"""The train/test split, declared once: which arena keys and seeds may be tuned on.

Tuning, ablations and development use the train split; every number the project reports
(README, REPORT, the BENCHMARKS headline) comes from the test split. The two are disjoint
ranges of procedural arena keys (`soiam_jax.world.procedural`), of the texture keys that
dress those arenas (`soiam_jax.world.textures`), and of seed offsets for the sweep's
seeds. A key outside a split's range is refused (`check`), so a test arena cannot be
asked for by a tuning tool under the train name, nor the reverse.

The hand-made scenes in `scenes/` are all tuned on (Experiment 1-4's rooms and `gallery`):
numbers measured in them are train numbers unless their seeds come from the test range.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Split:
    """One side of the split: half-open ranges [start, stop) of arena keys, texture keys
    and seed offsets (the sweep's seed i of the split is `seeds.start + i`)."""

    name: str
    arenas: range
    textures: range
    seeds: range

    def arena_key(self, index: int) -> int:
        """The split's `index`-th arena key."""
        return _nth(self.arenas, index, f"{self.name} arena")

    def seed(self, index: int) -> int:
        """The split's `index`-th seed."""
        return _nth(self.seeds, index, f"{self.name} seed")


TRAIN = Split("train", arenas=range(0, 1_000_000), textures=range(0, 1_000_000), seeds=range(0, 1_000_000))
TEST = Split("test", arenas=range(1_000_000, 2_000_000), textures=range(1_000_000, 2_000_000),
             seeds=range(1_000_000, 2_000_000))
SPLITS = {s.name: s for s in (TRAIN, TEST)}
TUNING_DEFAULT = "train"  # what tuning tools (ablations, development scripts) use unless told
REPORTING_DEFAULT = "test"  # what reporting tools (the README's numbers, the report) use unless told


def get(name: str) -> Split:
    """The split called `name` ("train" or "test"); ValueError otherwise."""
    if name not in SPLITS:
        raise ValueError(f"unknown split {name!r}; splits: {', '.join(SPLITS)}")
    return SPLITS[name]


def check(name: str, arena: int | None = None, texture: int | None = None, seed: int | None = None) -> Split:
    """The split `name`, after checking that the given keys lie in its ranges."""
    split = get(name)
    for what, value, keys in (("arena key", arena, split.arenas), ("texture key", texture, split.textures),
                              ("seed", seed, split.seeds)):
        if value is not None and int(value) not in keys:
            raise ValueError(f"{what} {value} is not in the {name} split "
                             f"([{keys.start}, {keys.stop}); the other split's keys are held apart)")
    return split


def of_arena(key: int) -> str:
    """The name of the split an arena key belongs to; ValueError if none."""
    for split in SPLITS.values():
        if int(key) in split.arenas:
            return split.name
    raise ValueError(f"arena key {key} is in no split ({', '.join(f'{s.name} [{s.arenas.start}, {s.arenas.stop})' for s in SPLITS.values())})")


def _nth(keys: range, index: int, what: str) -> int:
    if not 0 <= int(index) < len(keys):
        raise ValueError(f"{what} index {index} out of range [0, {len(keys)})")
    return keys.start + int(index)
