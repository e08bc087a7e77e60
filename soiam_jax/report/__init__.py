"""The reproduction of the paper's Experiments 1-4 (Tangruamsub et al., IEICE 2012, Sec. 5)
over many seeds, with its report; scripts/reproduce.py is its command line.

- `paper`: the paper's numbers and the reproduction's settings
- `configs`: `build_configs`, each experiment's Config and World
- `programs`: the jit(vmap) programs over seeds and their compile/export cache (`Units`)
- `run`: the experiments phase by phase, into the results dict (`reproduce`)
- `stats`, `text`: the numbers and their wording
- `figures`, `gifs`: the report's figures and animated episodes
- `markdown`, `differences`: REPORT.md
"""
