"""`mjx`, imported without the two lines mujoco-mjx prints when its optional Warp backend is
not installed ("Failed to import warp: ...", "Failed to import mujoco_warp: ..."): the
worlds run on MJX's JAX backend, so the probe's failure is expected, not news. Anything
else the import prints still reaches stdout."""

import contextlib
import io

_PROBE = ("Failed to import warp:", "Failed to import mujoco_warp:")

_printed = io.StringIO()
with contextlib.redirect_stdout(_printed):
    from mujoco import mjx  # noqa: E402
for _line in _printed.getvalue().splitlines():
    if not _line.startswith(_PROBE):
        print(_line)

__all__ = ["mjx"]
