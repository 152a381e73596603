"""The lifetime projection under one charger stopping rule, judged per ampere-hour.

Every strategy of ``LIFETIME_STRATEGIES`` cycles the cell (charge, 30-min rest, 1C
discharge) behind the same 4.2 V cut-off; CC-CV is tuned once on the fresh cell and
ends its CV phase at a current cut-off. The closed loop learns the lithium lost from the
rests before and after each charge and carries it over. Printed: cycles to 80 %, the
charge delivered and the lithium lost per ampere-hour (of the charge and of the cycle),
the highest voltage and the charges that missed SOC 0.9.

    python benchmarks/lifetime.py [--blocks 6] [--per-block 500] [--t-final 90]
"""

import argparse

import numpy as np
import pandas as pd

from agecharge_edu.studies.lifetime import LIFETIME_STRATEGIES, Cycling, project_lifetime


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blocks", type=int, default=6)
    ap.add_argument("--per-block", type=int, default=500)
    ap.add_argument("--t-final", type=float, default=90.0)
    args = ap.parse_args()
    rows = []
    for s in LIFETIME_STRATEGIES:
        r = project_lifetime(
            s, t_final_min=args.t_final, cycling=Cycling(args.per_block, args.blocks)
        )
        rows.append(
            {
                "strategy": s,
                "cycles to 80 %": round(r.cycles_to_eol),
                "extrapolated": r.extrapolated,
                "delivered first/last [Ah]": f"{r.delivered_Ah[0]:.3f} / {r.delivered_Ah[-1]:.3f}",
                "charge loss per Ah first/last [mAh/Ah]": (
                    f"{1e3 * r.charge_loss_per_Ah[0]:.4f} / {1e3 * r.charge_loss_per_Ah[-1]:.4f}"
                ),
                "cycle loss per Ah, mean [mAh/Ah]": round(1e3 * float(np.mean(r.loss_per_Ah)), 4),
                "final SOC first/last": f"{r.final_soc[0]:.4f} / {r.final_soc[-1]:.4f}",
                "max voltage [V]": round(float(np.max(r.max_voltage_V)), 4),
                "missed SOC 0.9": f"{r.missed} of {len(r.status)}",
            }
        )
    pd.set_option("display.width", 250)
    print(pd.DataFrame(rows).to_string(index=False))


if __name__ == "__main__":
    main()
