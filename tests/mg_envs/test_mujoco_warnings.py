"""`import mg_envs` routes MuJoCo's warnings to logging: no MUJOCO_LOG.TXT in the working folder."""

import subprocess
import sys

UNSTABLE_STEP = """
import mujoco, numpy as np
{before}
import mg_envs
model = mujoco.MjModel.from_xml_string(
    '<mujoco><worldbody><body><joint type="slide"/><geom size="0.1"/></body></worldbody></mujoco>')
data = mujoco.MjData(model)
data.qvel[0] = np.nan
mujoco.mj_step(model, data)
"""


def run_in(folder, before=""):
    return subprocess.run([sys.executable, "-c", UNSTABLE_STEP.format(before=before)], cwd=folder,
                          capture_output=True, text=True, check=True)  # fmt: skip


def test_an_unstable_step_logs_a_warning_and_writes_no_log_file(tmp_path):
    result = run_in(tmp_path)
    assert "MuJoCo: Nan, Inf or huge value in QVEL" in result.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_warning_handler_of_the_users_is_kept(tmp_path):
    result = run_in(tmp_path, before="mujoco.set_mju_user_warning(lambda message: print('mine:', message))")
    assert "mine: Nan, Inf" in result.stdout and "MuJoCo:" not in result.stderr
