"""How the ``tuned`` PID preset was chosen (docs/controllers.md): a grid over the outer gain,
the outer integral time and the inner-loop bandwidth, inner gains by (PID-4), on the shipped
nonlinear_step_remedies scenario (Prestero's REMUS, +-15 deg / 30 deg/s fins, 2 m step through
the reference generator, 60 s). Criterion: IAE; a run that diverges is out. Re-run: ``.venv/bin/python tools/tune_pid_preset.py``."""
import itertools
import math

from afsmc.control import PID
from afsmc.design import pid_design
from afsmc.scenario import Scenario


def main() -> None:
    sc = Scenario.load("nonlinear_step_remedies")
    model = sc.design_model()
    limit = math.radians(sc.spec.fins.max_deg)
    rows = []
    for Kp_z, T_z, w in itertools.product((0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8),
                                          (5.0, 10.0, 20.0, 50.0, 100.0),
                                          (0.8, 1.0, 1.2, 1.6, 2.0)):
        d = pid_design(model, Kp_z=Kp_z, T_z=T_z, theta_max=math.radians(30), w_theta=w,
                       zeta=0.8, ki_ratio=0.1, method="heave_pitch")
        res = sc.run(log=True, controller=PID(d, sc.spec.controller.period, u_limit=limit))
        m = res.scenario_metrics(0)
        z_end = res.series(0)["z"][-1] if res.ok[0] else math.nan
        ok = res.ok[0]
        rows.append((m["IAE"] if ok else math.inf, Kp_z, T_z, w, m["total_variation_u"], z_end))
    rows.sort()
    print("IAE      Kp_z  T_z    w_theta  fin_TV   z_end")
    for r in rows[:10]:
        print(f"{r[0]:<8.4g} {r[1]:<5} {r[2]:<6} {r[3]:<8} {r[4]:<8.3g} {r[5]:.4f}")


if __name__ == "__main__":
    main()
