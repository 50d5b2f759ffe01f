"""Boundary-layer SMC: the chattering a switching law makes on noisy sensors, and what the
layer does to it."""
from pathlib import Path

from afsmc.analysis.metrics import chattering_index
from afsmc.scenario import Scenario

NOISY = """
[sensors]
z = { noise_std = 0.01 }
theta = { noise_std = 0.002 }

[controllers.smc]
sigma = 0.001

[controllers.bl_smc]
phi = 0.2
"""


def test_boundary_layer_lowers_the_chattering_of_a_switching_smc(tmp_path):
    """The paper's linear plant and surface with noisy depth and pitch sensors and ideal
    fins. sigma -> 0 makes the paper's robust term a sign function (the law the boundary layer
    was invented for): its fin chatters at the controller rate. sat(s / phi) cuts the share
    of fin power above 1 Hz by more than half and the fin's total variation likewise."""
    src = Scenario.load("paper_case1_smc_uncertain")
    f = tmp_path / "noisy.toml"
    f.write_text(Path(src.folder / "paper_case1_smc_uncertain.toml").read_text()
                 .replace("duration = 50.0", "duration = 30.0\nseed = 3")
                 .replace("window = [15.0, 50.0]", "window = [15.0, 30.0]") + NOISY)
    sc = Scenario.load(f)
    out = {}
    for name in ("smc", "bl_smc"):
        ctrl, where = sc.controller_named(name)
        assert where == f"[controllers.{name}]"
        res = sc.run(controller=ctrl)
        assert res.ok[0]
        ser = res.series(0)
        out[name] = (chattering_index(ser["u_fin"], 1e-3), res.metrics["total_variation_u"][0])
    assert out["smc"][0] > 0.5                      # the switching law chatters
    assert out["bl_smc"][0] < 0.5 * out["smc"][0]
    assert out["bl_smc"][1] < 0.5 * out["smc"][1]
