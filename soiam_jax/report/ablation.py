"""The navigators and each piece of the repeat navigator, on the same explorations and tasks.

Every variant is a set of `nav` and `repeat` overrides on a protocol's config; all of them
navigate the same memories with the same task keys (`experiment.run_navigators`), so
differences are the navigators'. The random walk with an oracle stop is the paper navigator's baseline of
the same tasks. Rates are pooled over seeds × tasks with Wilson intervals.

Two views of the repeat navigator's pieces: each piece switched off in turn from the whole
navigator (rows "without ..."), and each piece switched on alone over the bare navigator
(`BARE`: nearest view by the paper's window, its recorded move replayed, a new plan at every
move; rows "+ ... alone"). Candidates and tracking overlap: the expected view is kept while
it is a candidate (within `candidate_ratio` × the best distance) or, with tracking, while it
is within `track_ratio` × the map's scale. So "without tracking" still keeps it while it is
a candidate, and "candidates alone" keeps it while it is one. `VARIANTS` only grows at its
end: its row numbers are what `scripts/ablate_navigator.py --only` records.
"""

from __future__ import annotations

import jax
import numpy as np

from soiam_jax import experiment, stats

VARIANTS = (
    ("paper navigator", {"nav.navigator": "paper"}),
    ("paper navigator, perfect recognition (oracle)", {"nav.navigator": "paper", "nav.perception": "oracle"}),
    ("repeat navigator (all pieces)", {"nav.navigator": "repeat"}),
    ("  without heading correction", {"nav.navigator": "repeat", "repeat.correct_heading": False}),
    ("  without shift matching (the paper's window)", {"nav.navigator": "repeat", "repeat.max_shift": 0}),
    ("  without smoothing", {"nav.navigator": "repeat", "repeat.view_blur": 0.0}),
    ("  without mean removal (lighting-sensitive)", {"nav.navigator": "repeat", "repeat.remove_mean": False}),
    ("  without candidates (nearest view only)", {"nav.navigator": "repeat", "repeat.candidate_ratio": 1.0}),
    ("  without spots (views turned on the spot as separate places)", {"nav.navigator": "repeat", "repeat.spots": False}),
    ("  with loop-closure links", {"nav.navigator": "repeat", "repeat.links": True}),
    ("  with links and reverse moves", {"nav.navigator": "repeat", "repeat.links": True, "repeat.reverse": True}),
    ("repeat navigator, image noise 0.08 while navigating", {"nav.navigator": "repeat", "nav.image_noise": 0.08}),
    ("repeat navigator, brightness +0.15 while navigating", {"nav.navigator": "repeat", "nav.brightness": 0.15}),
)

# The bare repeat navigator: every piece off, whatever the protocol switches on. Nearest view
# by the paper's 24-column window, its recorded move replayed open loop, a new plan from the
# nearest view at every move.
BARE = {"nav.navigator": "repeat", "repeat.max_shift": 0, "repeat.correct_heading": False, "repeat.candidate_ratio": 1.0,
        "repeat.track_ratio": 0.0, "repeat.view_blur": 0.0, "repeat.remove_mean": False, "repeat.spots": False,
        "repeat.failure_penalty": 0.0, "repeat.links": False, "repeat.reverse": False, "repeat.link_heading": False,
        "repeat.home_search": False, "repeat.distinctive": False, "repeat.sure_arrival": False, "repeat.sequence": False,
        "repeat.heading_gate": 0.0, "repeat.confirm_start": False, "repeat.arrive_tracked": False,
        "repeat.arrive_entered": False, "repeat.track_absolute": False, "repeat.goal_sweep": 0, "repeat.approach": 0,
        "repeat.belief": False}
_ALONE = "  + "

VARIANTS += (
    ("  without tracking beyond the candidates", {"nav.navigator": "repeat", "repeat.track_ratio": 0.0}),
    ("  without the cost of a failed move", {"nav.navigator": "repeat", "repeat.failure_penalty": 0.0}),
    ("repeat navigator, no pieces (nearest view, its recorded move, replan)", BARE),
    (f"{_ALONE}shift matching alone", {**BARE, "repeat.max_shift": 8}),
    (f"{_ALONE}shift matching and heading correction", {**BARE, "repeat.max_shift": 8, "repeat.correct_heading": True}),
    (f"{_ALONE}candidates alone (the expected view kept while it is one)", {**BARE, "repeat.candidate_ratio": 1.25}),
    (f"{_ALONE}tracking the expected view alone", {**BARE, "repeat.track_ratio": 0.5}),
    (f"{_ALONE}smoothing alone", {**BARE, "repeat.view_blur": 0.5}),
    (f"{_ALONE}mean removal alone", {**BARE, "repeat.remove_mean": True}),
    (f"{_ALONE}spots alone", {**BARE, "repeat.spots": True}),
    (f"{_ALONE}the cost of a failed move alone", {**BARE, "repeat.failure_penalty": 3.0}),
    (f"{_ALONE}loop-closure links alone", {**BARE, "repeat.links": True}),
)
RANDOM_WALK = "random walk, oracle stop"
PAPER_NAVIGATOR, REPEAT_NAVIGATOR = VARIANTS[0][0], VARIANTS[2][0]  # the two navigators' rows, by name


def _section(name: str) -> int:
    """Where a row goes in a table: the paper's navigator, the whole repeat navigator and its
    pieces off, the perturbed runs, the bare navigator and its pieces alone, the random walk."""
    if name.startswith(PAPER_NAVIGATOR):
        return 0
    if name == REPEAT_NAVIGATOR or (name.startswith("  ") and not name.startswith(_ALONE)):
        return 1
    if name.startswith("repeat navigator, no pieces") or name.startswith(_ALONE):
        return 3
    return 4 if name == RANDOM_WALK else 2


def ordered(rows: list[dict]) -> list[dict]:
    """Rows in table order (`_section`), each section in `VARIANTS` order."""
    index = {name: i for i, (name, _) in enumerate(VARIANTS)}
    return sorted(rows, key=lambda r: (_section(r["variant"]), index.get(r["variant"], len(index))))


def configs(base: experiment.Config, variants=VARIANTS) -> tuple:
    return tuple(base.replace(settings) for _, settings in variants)


def run(base: experiment.Config, keys: jax.Array, variants=VARIANTS) -> list[dict]:
    """One row per variant (and the random walk): success, SPL, outcomes, over `keys`."""
    cs = configs(base, variants)
    world = experiment.load_world(base)
    def metrics(k):  # only the metrics leave the program: no episode images kept per variant
        return tuple(out["metrics"] for out in experiment.run_navigators(world, cs, k))

    outs = jax.device_get(jax.jit(jax.vmap(metrics))(keys))
    rows = []
    for (name, settings), m in zip(variants, outs):
        success = np.asarray(m["success"])
        rows.append(dict(variant=name, settings=settings, success=int(success.sum()), runs=int(success.size),
                         interval=stats.wilson(int(success.sum()), int(success.size)),
                         spl=float(np.mean(m["spl"])), moves=float(np.mean(m["moves"])),
                         outcomes=np.bincount(np.asarray(m["outcome"]).ravel(), minlength=5).tolist()))
    explored = memories(outs[0])
    for row in rows:
        row["memories"] = explored
    base_success = np.asarray(outs[0]["baseline_success"])
    rows.append(dict(variant=RANDOM_WALK, settings={}, success=int(base_success.sum()),
                     runs=int(base_success.size), interval=stats.wilson(int(base_success.sum()), int(base_success.size)),
                     spl=float("nan"), moves=float("nan"), outcomes=[], memories=explored))
    return rows


def memories(m: dict) -> dict:
    """What each seed's exploration learned, per seed (the same for every row of a run): the
    number of place nodes, clusters, associations and map edges. Two runs with other
    memories almost never agree on all of them (`scripts/ablate_navigator.py --merge`)."""
    return {name: np.asarray(m[name]).astype(int).tolist()
            for name in ("place_nodes", "place_clusters", "associations", "map_edges")}


def markdown(rows: list[dict]) -> str:
    lines = ["| navigator | true success | 95 % interval | SPL | moves | outcomes (reached / no path / lost / out of moves) |",
             "|---|---|---|---|---|---|"]
    for r in ordered(rows):
        value, low, high = r["interval"]
        outcomes = " / ".join(str(n) for n in r["outcomes"][1:]) if r["outcomes"] else "—"
        spl = "—" if np.isnan(r["spl"]) else f"{r['spl']:.2f}"
        moves = "—" if np.isnan(r["moves"]) else f"{r['moves']:.1f}"
        name = r["variant"]
        note = " (on the bare navigator)" if name.startswith(_ALONE) else " (piece off/on)" if name.startswith("  ") else ""
        lines.append(f"| {name.strip()}{note} | "
                     f"{r['success']}/{r['runs']} = {100 * value:.1f} % | [{100 * low:.1f}, {100 * high:.1f}] | "
                     f"{spl} | {moves} | {outcomes} |")
    return "\n".join(lines)
