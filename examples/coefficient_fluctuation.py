"""You et al.'s regression against the paper's estimator: coefficient fluctuation.

Case 2 (110 dB noise, 6.2 ms filter). Both policies expose their placement
law in the eq. (20) form p = β1 ẋ_f^{n−1} + β2 ẋ_f^n + β3; You et al.'s
unregularised fit of p = c1 v + c2 (v − ẋ_d) + c3 is β = [c1 + c2, −c2, c3].
Prints the spread of β over the second half of the walk and writes
``coefficient_fluctuation.png`` (or the path given as the first argument).
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from footplace.experiments import load_scenario, simulate  # noqa: E402

out = sys.argv[1] if len(sys.argv) > 1 else "coefficient_fluctuation.png"
scenario = load_scenario("case2")
seeds = np.arange(20)
fig, axes = plt.subplots(1, 3, figsize=(11, 3.2))
for method, color in (("you", "tab:orange"), ("online", "tab:blue")):
    log = simulate([scenario] * len(seeds), method, seeds=seeds).axis(0)  # sagittal: beta (steps, n, 3)
    half = log.beta.shape[0] // 2
    spread = log.beta[half:].std(axis=0).mean(axis=0)  # per coefficient, mean over seeds
    values = ", ".join(f"{s:.2e}" for s in spread)
    print(f"{method:>7}: std of beta over steps {half}-{log.beta.shape[0]}: {values}")
    for j, ax in enumerate(axes):
        ax.plot(log.time_end, log.beta[:, 0, j], color=color, label=method)
        ax.set_title(f"$\\beta_{j + 1}$")
        ax.set_xlabel("time [s]")
axes[0].legend()
fig.suptitle("Case 2: placement coefficients per step, seed 0")
fig.subplots_adjust(left=0.07, right=0.98, bottom=0.17, top=0.82, wspace=0.35)
fig.savefig(out, dpi=80)
