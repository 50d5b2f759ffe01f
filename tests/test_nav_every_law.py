"""Every controller flies the shipped navigation dive on a Kalman filter's estimate without a
DVL (issue 35, item 6), and what each loses against its true state is measured."""
import numpy as np

from afsmc.analysis.compare import build_controllers
from afsmc.scenario import Scenario
from afsmc.scenario.controller_specs import CONTROLLER_TYPES
from afsmc.sim import RunStatus


def test_every_controller_flies_the_dive_on_estimates_without_a_dvl():
    sc = Scenario.load("realistic_navigation")
    truth = sc.with_estimator("truth")
    assert sc.spec.sensors.dvl_max_altitude < 100.0 - 10.0          # no lock in mid-water
    losses = {}
    for name, ctrl, _ in build_controllers(sc, CONTROLLER_TYPES):
        on_est = sc.run(log=True, controller=ctrl)
        on_truth = truth.run(log=False, controller=ctrl)
        assert on_est.status == (RunStatus.OK,), (name, on_est.message())
        assert on_truth.status == (RunStatus.OK,), (name, on_truth.message())
        s = on_est.series(0)
        assert np.all(s["w_meas"] == 0.0)                         # the DVL never locked
        assert np.all(np.isfinite(s["u_cmd"]))
        assert on_est.metrics["est_rms_w"][0] < 0.05
        losses[name] = on_est.metrics["IAE"][0] - on_truth.metrics["IAE"][0]
    assert len(losses) == len(CONTROLLER_TYPES)
    # the estimate costs something: a measured loss, not zero, for every law
    assert all(abs(v) > 1e-6 for v in losses.values()), losses
