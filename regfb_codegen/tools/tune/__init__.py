"""``regfb tune``: the gains of a spec searched for the smallest worst tracking error (stage
**tools**).

The gains of Li and Cheah (Automatica 2013), Eqs. (28)-(55), found in the spec file
(:mod:`.yamledit`), are searched by an Optuna study (:mod:`.study`) whose trials (:mod:`.evaluate`)
run the lean closed loop in C, or MuJoCo for a spec whose plant it is, over a robustness set of
starts and plants (:mod:`.tune`) on Dask;
the tuned spec keeps the file's comments and layout, and a report with figures is written
(:mod:`.report`).
"""

from regfb_codegen.tools.tune.tune import TuneSettings, robustness_set, run_tune

__all__ = ["TuneSettings", "robustness_set", "run_tune"]
