"""The Config and World of each of the paper's Experiments 1-4 (Sec. 5.3-5.6), from their
declarative protocols (`soiam_jax.protocols`)."""

from __future__ import annotations


def build_configs(only, sizes: dict, quick: bool, overrides=()) -> tuple[dict, dict]:
    """(configs, worlds) of the experiments in `only`: each protocol's config for the mode,
    then the user's `--set group.field=value` overrides, which win (for Exp 4 the protocol's
    number of legs is kept when only `explore.guide_leg_moves` changes), except the 40-image
    Exp 1 run, which is always the paper's 40 images. Raises ValueError (or KeyError) on a
    bad override or task. `sizes` is kept for the seed count; explorations are the protocols'."""
    from soiam_jax import experiment, protocols

    del sizes
    mode = "quick" if quick else "full"
    overrides = tuple(overrides)
    worlds, configs = {}, {}
    for name in only:
        protocol = protocols.get(name)
        config = configs[name] = protocol.config(mode, overrides)
        if name == "exp1" and not quick:  # the paper's 40 images x 20 windows = 800 sub-images (one more program)
            configs["exp1_40"] = config.replace({"explore.moves": protocols.exp1.PAPER_IMAGES - 1})
        if protocol.navigate_in:  # phases apart: every arena of the protocol
            for scene in protocol.scenes + (protocol.navigate_in,):
                worlds[scene] = experiment.load_world(config, scene)
            config.tasks_for(worlds[protocol.navigate_in])
        else:
            worlds[name] = experiment.load_world(config)
            config.tasks_for(worlds[name])
        if config.explore.policy == "guide":
            config.guide_plan(worlds[name])
    if any(c.memory.features != "raw" for c in configs.values()):
        raise ValueError("reproduce.py runs the paper's raw-pixel input layer; for learned features "
                         "use scripts/compare_features.py")
    return configs, worlds
