"""Accuracy of both surrogates against the DFN (goal: <= 3 mV for the voltage and eta2).

    python benchmarks/surrogates.py

On the validation profile of Fig. 3 (a smooth 100-min charge) and on the pulsed charge
(:func:`agecharge_edu.surrogate.model.pulse_profile`, which no identification and no tuning
used): the RMSE and the largest error of the voltage and of ``eta2``, the ``sn_surf``
RMSE, and the capacity loss each loss model predicts against the DFN's own.
"""

import numpy as np

from agecharge_edu.metrics import rmse
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.surrogate.identification import identify
from agecharge_edu.surrogate.model import pulse_profile, validation_profile

if __name__ == "__main__":
    plant = DFN()
    surrogates = {kind: identify(plant, kind=kind) for kind in ("scheduled", "paper")}
    for name, current in (
        ("validation", validation_profile(plant)),
        ("pulse", pulse_profile(plant)),
    ):
        dfn = plant.simulate(current, soc0=0.2)
        print(f"{name} profile ({current.size} s, DFN Q_l {1e3 * dfn.q_loss[-1]:.4f} mAh):")
        for kind, sur in surrogates.items():
            pred = sur.simulate(current, soc0=0.2)
            cells = []
            for out in ("voltage", "eta2"):
                err = getattr(pred, out) - getattr(dfn, out)
                cells.append(
                    f"{out} RMSE {1e3 * rmse(getattr(pred, out), getattr(dfn, out)):5.2f} mV "
                    f"(max {1e3 * np.max(np.abs(err)):5.1f})"
                )
            losses = {
                loss: sur.simulate(current, soc0=0.2, loss=loss).q_loss[-1] / dfn.q_loss[-1] - 1.0
                for loss in ("paper", "calibrated", "corrected")
            }
            print(
                f"  {kind:9s} "
                + ", ".join(cells)
                + f", sn_surf RMSE {rmse(pred.sn_surf, dfn.sn_surf):.4f}"
            )
            print(
                "            Q_l error: "
                + ", ".join(f"{loss} {100 * err:+.1f} %" for loss, err in losses.items())
            )
