"""Where the reproduction's numbers and the paper's disagree (Sec. 5.3-5.7), as plain
statements with the evidence: the report's "Where this reproduction differs" section."""

from __future__ import annotations

from soiam_jax.config import Config
from soiam_jax.report.paper import PAPER_GOAL_IMAGES, TOWARD
from soiam_jax.report.text import num, outcomes_text, pct, verdict


def differences(R) -> list[str]:
    """Plain statements of where our numbers and the paper's disagree, with the evidence."""
    E = R["experiments"]
    configs = {k: Config.from_dict(c) for k, c in R["configs"].items()}  # also an earlier, flat results.json
    out = []
    if R["mode"] == "quick":
        out.append(f"This is a quick run ({R['seeds']} seeds, short explorations): differences below may be noise; "
                   "the full run decides.")
    if "exp1" in E:
        e = E["exp1"]
        c40 = e["cluster_sizes_40_images"]
        what = "from the same 800 sub-images (40 images × 20 windows)"
        if c40 is None:
            c40 = e["cluster_sizes"]
            what = f"from {e['sub_images']} sub-images ({e['images']} images; the 40-image run is skipped in --quick)"
        k = c40["clusters"]["mean"]
        if abs(k - 11) > 3:
            out.append(f"Exp 1, clusters: the paper found 11 clusters in 800 sub-images; {what} our memory forms "
                       f"{k:.1f} on average (range {c40['clusters']['min']:.0f}-{c40['clusters']['max']:.0f}), "
                       f"{c40['singletons']['mean']:.1f} of them single nodes, the largest holding "
                       f"{100 * c40['largest_share']['mean']:.0f} % of the nodes. Our arena, textures, noise and SOINN "
                       f"parameters are not the paper's Webots world, so cluster counts are not directly comparable, "
                       f"but a memory made mostly of single-node clusters is not the paper's compact 11-cluster one.")
        else:
            out.append(f"Exp 1, clusters: {k:.1f} clusters {what} on average, close to the paper's 11.")
        for j, kk in enumerate(PAPER_GOAL_IMAGES):
            t = e["per_task"][j]
            if t["success"]["rate"] < 0.5:
                out.append(f"Exp 1, goal = training image {kk}: the paper shows one successful run (Fig. 12); over "
                           f"{t['success']['n']} seeds we reach it in {pct(t['success'])} (outcomes: "
                           f"{outcomes_text(t['outcomes'])}; the robot's first plan existed in {pct(t['path_found'])}).")
            else:
                out.append(f"Exp 1, goal = training image {kk}: reached in {pct(t['success'])} of seeds; the paper "
                           f"shows a single successful run (Fig. 12).")
    if "exp2" in E:
        a, b = E["exp2"]["after_phase1"]["per_task"][0], E["exp2"]["after_phase2"]["per_task"][0]
        if a["path_found"]["rate"] > 0:
            n = a["success"]["n"]
            out.append(f"Exp 2, after phase 1: the paper says no path from one to two exists; our robot planned a "
                       f"path in {pct(a['path_found'])} of seeds although phase 1 never saw place two: the image of "
                       f"block two localized to a phase-1 cluster (within σ_r) in {n - a['goal_off_map']} of {n} seeds, "
                       f"and the map linked the start to that cluster. True success {pct(a['success'])}; outcomes "
                       f"{outcomes_text(a['outcomes'])}.")
        else:
            out.append(f"Exp 2, after phase 1: no path in any seed, as in the paper (outcomes {outcomes_text(a['outcomes'])}).")
        if b["success"]["rate"] < 0.5:
            out.append(f"Exp 2, after phase 2: the paper shows the robot reaching block two (Fig. 14); we reach it in "
                       f"{pct(b['success'])} (path found {pct(b['path_found'])}; outcomes {outcomes_text(b['outcomes'])}).")
        else:
            out.append(f"Exp 2, after phase 2: reached in {pct(b['success'])}, as the paper's Fig. 14 shows "
                       f"(path found {pct(b['path_found'])}).")
        if b["path_found"]["rate"] <= a["path_found"]["rate"]:
            out.append("Exp 2: the second phase did not raise the rate of found paths — the incremental-learning "
                       "effect the paper shows is not visible in these numbers.")
    if "exp3" in E:
        for cmd, t in zip(E["exp3"]["commands"], E["exp3"]["per_task"]):
            if t["success"]["rate"] < 0.5:
                out.append(f"Exp 3, \"{cmd['command']}\": the paper shows one successful run (Fig. 17); we reach the "
                           f"goal in {pct(t['success'])} (outcomes {outcomes_text(t['outcomes'])}).")
    if "exp4" in E:
        p = E["exp4"]["pooled"]
        out.append(f"Exp 4: {pct(p['success'])} of runs reached the named room — {verdict(p['success'])}; "
                   f"random walk {pct(p['baseline_success'])}; outcomes {outcomes_text(p['outcomes'])}.")
        worst = min(E["exp4"]["per_task"], key=lambda r: r["success"]["rate"])
        out.append(f"Exp 4, hardest room: `{worst['task']}` at {pct(worst['success'])}.")
        out.append(f"Exp 4, the paper's measure: Table 2 counts \"the times that a robot goes in the correct path\", "
                   f"not arrivals within a radius. Read as ending on the goal's way ({TOWARD}; "
                   f"`experiment.toward_goal`), ours is {pct(p['toward_goal'])} "
                   f"against the random walk's {pct(p['baseline_toward_goal'])} — "
                   f"{verdict(p['toward_goal'])}.")
        if p["success"]["rate"] < 0.5:
            r = E["exp4"].get("start_recognition")
            seen = (f" Measured in this run: the exploration image nearest to the start view faces within "
                    f"{r['tolerance']} rad of the true heading in {pct(r['right'])} of the runs, and a quarter or "
                    f"half turn off in {pct(r['quarter_turn'])} and {pct(r['half_turn'])}.") if r else ""
            out.append("Exp 4, why below the paper: the start is often recognized right (below), but the map's "
                       "links between the legs' turns at the centre are often wrong. In a measurement on 8 seeds "
                       "only half of them joined views a turn step apart or less, and 29 % joined views a quarter or "
                       "half turn apart (from the centre such views show the same ring of blocks with other "
                       "textures). After such a link the robot believes it faces another way and turns back and "
                       "forth; most failures end out_of_moves at the centre (README, 'Honest status')." + seen)
            o = E["exp4"].get("oracle_perception")
            if o:
                out.append(f"Exp 4, recognition or map: with perfect place recognition while navigating (the "
                           f"exploration view nearest to the true pose, `perception=oracle`) the same memories reach "
                           f"{pct(o['pooled']['success'])} (outcomes {outcomes_text(o['pooled']['outcomes'])}), "
                           f"against {pct(p['success'])} with the camera: "
                           + ("still below the paper, so the map learned from the camera (its places and links), "
                              "not only recognition while navigating, keeps the robot from the goal."
                              if o["pooled"]["success"]["high"] < 0.9 else
                              "its interval reaches the paper's 90 %, so recognition while navigating may be "
                              "most of the gap."))
    for name, rows in (("Exp 1", E.get("exp1", {}).get("per_task")), ("Exp 2 after phase 2",
                       E.get("exp2", {}).get("after_phase2", {}).get("per_task")),
                       ("Exp 3", E.get("exp3", {}).get("per_task")), ("Exp 4", E.get("exp4", {}).get("per_task"))):
        if rows:
            at_start = sum(r["reached_at_start"] for r in rows)
            really = sum(r["reached_at_start_true"] for r in rows)
            n = sum(r["success"]["n"] for r in rows)
            if at_start:
                out.append(f"{name}: {at_start} of {n} runs stopped at step 0 as 'reached': the start view and the goal "
                           f"localized to the same place, so the robot believed it had arrived without moving; "
                           f"{really} of them were true successes (the start already within the success radius)"
                           + (", the others show places too coarse to tell start from goal." if really < at_start else "."))
    for name, key in (("Exp 1", "exp1"), ("Exp 3", "exp3"), ("Exp 4", "exp4")):
        cap = configs[key].memory.place_capacity if key in configs else None
        if key in E and cap and E[key]["memory"]["place_nodes"]["max"] >= cap:
            full = E[key]["per_seed"]
            out.append(f"{name}: the image memory was full ({cap} of {cap} nodes) in "
                       f"{sum(r['place_nodes'] >= cap for r in full)} of {len(full)} seeds: further sub-images could "
                       f"only update the nearest node (memory overflow), so the map was learned at capacity.")
    if "exp1" in E and E["exp1"]["cluster_sizes"]["largest_image_share"]["mean"] > 0.5:
        cs = E["exp1"]["cluster_sizes"]
        out.append(f"Exp 1: the largest image cluster holds {100 * cs['largest_image_share']['mean']:.0f} % of the "
                   f"exploration images on average (over {cs['clusters']['n']} seeds), while most other clusters are "
                   f"single nodes ({num(cs['singletons'], 0)} singletons): one catch-all cluster plus noise, not the "
                   f"paper's 11 distinct places."
                   + (" (The map is built over single nodes here, place_unit=node, so navigation does not use these "
                      "clusters as its places.)" if configs["exp1"].memory.place_unit == "node" else ""))
    for name in ("exp1", "exp3", "exp4"):
        if name in E:
            p = E[name]["pooled"]
            if p["success"]["rate"] <= p["baseline_success"]["rate"]:
                out.append(f"Exp {name[-1]}: the navigator ({pct(p['success'])}) does no better than the random walk with an "
                           f"oracle stop ({pct(p['baseline_success'])}).")
    reach = []
    for label, key, sub in (("Exp 1", "exp1", None), ("Exp 2 phase 1", "exp2", "phase1"),
                            ("Exp 2 phase 2", "exp2", "phase2"), ("Exp 3", "exp3", None)):
        if key in E and "extent_m" in E[key]:
            m = E[key]["extent_m"] if sub is None else E[key]["extent_m"][sub]
            moves = configs[key].explore.moves
            reach.append((label, m, moves))
    if reach and min(m["mean"] for _, m, _ in reach) < 0.3:
        out.append("The random-walk exploration covers little ground: the farthest training image lay, per seed on "
                   "average, " + "; ".join(f"{label} {m['mean']:.2f} m (max {m['max']:.2f} m) in {moves} moves"
                                           for label, m, moves in reach)
                   + " from the start, in arenas 1.2 m wide whose places are 0.25-0.35 m from the centre. Places "
                   "the exploration never came near cannot be on the map, which bounds every navigation result "
                   "above (see exp2_coverage.png). Coverage is not the only limit, though: with "
                   "`--set explore.walk=wander` (full speed on random arcs) and 150 moves a phase, Exp 2's phase 2 came within "
                   "0.04 m of place two's site, yet the goal view's nearest node stayed as far as an unrelated view "
                   "(8.6-9.0 against 8.7; 8 seeds, measured once, experiment.py's docstring): passing a place is not seeing it from the site's "
                   "heading.")
    out.append("Timing: the paper's 16 s (map) and < 2 min (path) were measured on one run in 2012 Webots; ours "
               "include simulating the robot and rendering its camera in MJX, and are per seed of a vmapped batch.")
    return out
