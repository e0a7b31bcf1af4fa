"""The paper's published figures (Fossati, Fadel Miguel and Paucar Casas 2019), as data.

``workbench/data/paper_reference.json`` holds facts copied from the paper: Table 5 (vehicle),
Table 6 (x_R), Eqs. 39-44 (bounds), Table 7 (NSGA-II), Tables 8-11 (x_R's statistics, natural
frequencies and mode shapes) and the headline changes of x_TP. Its ``source`` key names the
paper. :func:`workbench.reproduce.reproduce` sets the workbench's values beside them.

What does not reproduce, and why (docs/paper.md): the paper's
absolute F1 (0.2625 m/s²) and F2 (0.1811). Implementing ISO 2631-1 and Eq. 25 as stated gives
about 0.51 m/s² and 0.107; no PSD normalisation or weighting variant reproduces the paper's
numbers. The workbench implements the standards and does not tune to them.
"""

from __future__ import annotations

import functools
import json
from importlib import resources

NOT_REPRODUCED = {
    "F1": ("the paper's absolute F1 does not follow from ISO 2631-1 as stated (Eqs. 23-24); an independent "
           "implementation gives about 0.51 m/s²; compare relative changes between designs instead"),
    "F2": ("the paper's absolute F2 does not follow from Eq. 25 as stated; an independent implementation gives "
           "about 0.107; the mean of the magnitudes |F_di/G_i| (--load-factor absolute) gives about 0.178, within "
           "2 % of the paper: a reading of Eq. 25, not a fit"),
    "F1_var": "follows from F1's level, which does not reproduce",
}


@functools.cache
def _text() -> str:
    return resources.files("workbench").joinpath("data/paper_reference.json").read_text(encoding="utf-8")


def paper_data() -> dict:
    """The paper's reference values: a fresh dict on each call (the cache holds only the text)."""
    return json.loads(_text())
