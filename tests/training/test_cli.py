"""The `mg` command: list, the JSON contract of eval and bench, and argument errors."""

import json

import imageio.v3 as iio
import numpy as np
import pytest

from mg_policies.iflow import load_checkpoint
from training.arguments import parse_list, parse_scenes
from training.cli import main
from training.experiments.lasa import lasa_s2_iterations, lasa_s2_jobs

ENV_S2 = "mg/S2VectorField-v0"


def read(path):
    document = json.loads(path.read_text())
    assert set(document) == {"experiment", "rows", "meta"}
    assert {"seed", "git", "host"} <= set(document["meta"])
    return document["rows"]


def test_list_prints_the_registered_ids(capsys):
    main(["list"])
    assert "mg/CageReach-v0" in capsys.readouterr().out.split()


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_bench_env_rows(tmp_path):
    wrappers = "cep,direct-osc,residual-osc,iflow-goal"  # grasp-cost plans a pick per step: its own test
    main(["bench", "env", "--steps", "50", "--wrappers", wrappers, "--json", str(tmp_path / "env.json")])
    rows = read(tmp_path / "env.json")
    by_env = {row["env"]: row for row in rows if row["wrapper"] == "none"}
    assert set(by_env) >= {"mg/CageReach-v0", "mg/S2VectorField-v0"}
    assert all(row["env_steps_per_s"] > 0 for row in rows)
    assert by_env["mg/CageReach-v0"]["raw_mj_steps_per_s"] > 0
    assert by_env["mg/S2VectorField-v0"]["raw_mj_steps_per_s"] is None  # no MuJoCo physics to compare with
    wrapped = {(row["env"], row["wrapper"]): row for row in rows if row["wrapper"] != "none"}
    assert {("mg/PuckHit-v0", name) for name in ("cep", "direct-osc", "residual-osc")} <= set(wrapped)
    assert ("mg/S2VectorField-v0", "iflow-goal") in wrapped and ("mg/SE2Peg-v0", "cep") not in wrapped
    for row in wrapped.values():  # 10 env steps per agent step, fewer only where an episode ended
        assert 5 * row["agent_steps_per_s"] < row["env_steps_per_s"] <= 10 * row["agent_steps_per_s"] * 1.0001


def test_bench_env_names_the_wrappers_it_skips_and_counts_a_one_step_envs_physics(tmp_path, capsys):
    main(["bench", "env", "--envs", "mg/SE2Peg-v0", "mg/GraspMug-v0", "--steps", "2", "--wrappers", "iflow-goal",
          "--json", str(tmp_path / "env.json")])  # fmt: skip
    assert "skipped iflow-goal on mg/SE2Peg-v0: the arm's field policy needs a checkpoint" in capsys.readouterr().out
    by_env = {row["env"]: row for row in read(tmp_path / "env.json")}
    assert by_env["mg/SE2Peg-v0"]["mj_steps_per_env_step"] == 5
    assert 100 <= by_env["mg/GraspMug-v0"]["mj_steps_per_env_step"] <= 1500  # a grasp test: close, lift, shake, hold


def test_eval_cage_rows_and_plot(tmp_path):
    path = tmp_path / "cage.json"
    main(["eval", "cage", "--methods", "cep", "--scenes", "one_obstacle", "--episodes", "1", "--json", str(path)])
    (row,) = read(path)
    assert set(row) == {"method", "scene", "goal", "episodes", "success", "collide", "mean_time_to_goal_s"}
    assert (row["method"], row["scene"], row["episodes"], row["collide"]) == ("cep", "one_obstacle", 1, 0)
    assert path.with_suffix(".png").stat().st_size > 0


def test_bench_cep_times_cep_and_the_baselines_on_the_same_states(tmp_path):
    path = tmp_path / "cep.json"
    main(
        [
            "bench",
            "cep",
            "--scenes",
            "one_obstacle",
            "--particles",
            "5,20",
            "--steps",
            "1",
            "--states",
            "30",
            "--fast-noise",
            "--json",
            str(path),
        ]
    )
    rows = read(path)
    reference, fast = "cep (numpy reference)", "cep (float32 noise)"
    assert [(r["method"], r["particles"]) for r in rows] == [
        ("cep", 5), ("cep", 20), (fast, 5), (fast, 20), (reference, 5), (reference, 20), ("rmp", None), ("apf", None)
    ]  # fmt: skip
    assert all(0 < r["median_ms"] <= r["p95_ms"] for r in rows)


def test_bench_cep_ablation_counts_successes_per_setting(tmp_path):
    path = tmp_path / "cep.json"
    common = ["--scenes", "one_obstacle", "--particles", "2,20", "--steps", "1", "--states", "25", "--repeats", "1"]
    main(["bench", "cep", *common, "--ablation", "--episodes", "2", "--json", str(path)])
    rows = read(tmp_path / "cep_ablation.json")
    assert [(r["particles"], r["steps"], r["episodes"]) for r in rows] == [(2, 1, 2), (20, 1, 2)]
    assert all(0 <= r["success"] + r["collide"] <= 2 for r in rows)
    assert (rows[1]["success"], rows[1]["collide"]) == (2, 0)  # 20 particles pass the obstacle from these starts


@pytest.mark.parametrize(
    "argv, message",
    [
        (["eval", "cage", "--scenes", "cage_3"], "unknown scenes ['cage_3']"),
        (["eval", "cage", "--methods", "cep,mpc"], "unknown methods ['mpc']"),
        (["bench", "cep", "--particles", "0,50"], "--particles must be integers >= 1"),
        (["bench", "cep", "--steps", "one"], "--steps must be comma-separated integers"),
        (["eval", "lasa-2d", "--shapes", "Circle"], "unknown shapes ['Circle']"),
        (["record", "mg/S2VectorField-v0", "--env-kwargs", "{shape"], "--env-kwargs takes a JSON object"),
        (["record", "mg/S2VectorField-v0", "--env-kwargs", "[1, 2]"], "--env-kwargs takes a JSON object like"),
        (["record", "mg/S2VectorField-v0", "--policy-kwargs", "3"], "--policy-kwargs takes a JSON object like"),
        (["record", "mg/S2VectorField-v0", "--policy", "nope:x"], "policy 'nope:x': cannot import module 'nope'"),
        (["record", "mg/Nope-v0"], "unknown env ids ['mg/Nope-v0']; the registered ids: ['mg/CageReach-v0'"),
        (["record", "mg/S2VectorField-v0", "--policy", "cep"], "policy 'cep' does not fit mg/S2VectorField-v0; its"),
        (["record", "mg/CageReach-v0", "--env-kwargs", '{"scene": "bogus"}'], "cannot make mg/CageReach-v0 with"),
        (["record", "mg/CageReach-v0", "--env-kwargs", '{"colour": 1}'], "cannot make mg/CageReach-v0 with"),
        (["record", "mg/CageReach-v0", "--size", "5000"], "cannot make mg/CageReach-v0 with"),
        (["record", "mg/CageReach-v0", "--policy", "cep", "--policy-kwargs", '{"particles": 0}'], "policy 'cep' with"),
        (["record", "mg/CageReach-v0", "--out", "x.txt"], "--out must name a .gif file"),
        (["record", ENV_S2, "--policy", "field", "--policy-kwargs", '{"checkpoint": "no.pt"}'], "policy 'field' with"),
        (["bench", "env", "--envs", "mg/Nope-v0"], "unknown env ids ['mg/Nope-v0']"),
        # argument values argparse rejects: the subcommand is named
        (["bench", "env", "--steps", "-5"], "bench env: argument --steps: must be an integer >= 1, got '-5'"),
        (["bench", "cep", "--threads", "0"], "bench cep: argument --threads: must be an integer >= 1, got '0'"),
        (["bench", "cep", "--states", "0"], "bench cep: argument --states: must be an integer >= 1"),
        (["bench", "cep", "--repeats", "0"], "bench cep: argument --repeats: must be an integer >= 1"),
        (["bench", "cep", "--device", "bogus"], "bench cep: argument --device: 'bogus' is not a torch device"),
        (["eval", "cage", "--particles", "0"], "eval cage: argument --particles: must be an integer >= 1"),
        (["eval", "cage", "--steps", "0"], "eval cage: argument --steps: must be an integer >= 1"),
        (["eval", "cage", "--seed", "-1"], "eval cage: argument --seed: must be an integer >= 0, got '-1'"),
        (["eval", "lasa-s2", "--iterations", "-1"], "eval lasa-s2: argument --iterations: must be an integer >= 1"),
        (["eval", "lasa-s2", "--radius", "-1"], "eval lasa-s2: argument --radius: must be a finite number > 0"),
        (["eval", "lasa-s2", "--radius", "inf"], "eval lasa-s2: argument --radius: must be a finite number > 0"),
        (["eval", "lasa-s2", "--radius", "3.2"], "eval lasa-s2: argument --radius: must be below pi"),
        (["eval", "lasa-2d", "--iterations", "0"], "eval lasa-2d: argument --iterations: must be an integer >= 1"),
        (["eval", "peg", "--data-fractions", "0.1,0"], "--data-fractions must be numbers in (0, 1], got '0.1,0'"),
        (["eval", "peg", "--data-fractions", "half"], "--data-fractions must be comma-separated numbers in (0, 1]"),
        (["eval", "peg", "--models", "se2-bounded,vae"], "unknown models ['vae']"),
        (["eval", "peg", "--demos", "0"], "eval peg: argument --demos: must be an integer >= 1"),
        (["eval", "pour", "--models", "se3-bounded,rpy"], "unknown models ['rpy']"),
        (["eval", "pour", "--starts", "near"], "unknown starts ['near']"),
        (["eval", "pour", "--scenarios", "windy"], "unknown scenarios ['windy']"),
        (["eval", "pour", "--episodes", "0"], "eval pour: argument --episodes: must be an integer >= 1"),
        (["bench", "iflow", "--batch", "1,0"], "--batch must be integers >= 1, got '1,0'"),
        (["bench", "iflow", "--charts", "so5"], "unknown charts ['so5']"),
        (["bench", "iflow", "--threads", "0"], "bench iflow: argument --threads: must be an integer >= 1"),
        (["record", "mg/CageReach-v0", "--seed", "-3"], "record: argument --seed: must be an integer >= 0"),
        (["demo", "--seed", "x"], "demo: argument --seed: must be an integer >= 0, got 'x'"),
        (["record", "mg/CageReach-v0", "--steps", "1.5"], "record: argument --steps: must be an integer >= 1"),
        (["bench", "nothing"], "bench: argument target: invalid choice: 'nothing'"),
        (["bench", "env", "--wrappers", "cep,pid"], "unknown wrappers ['pid']"),
        (["eval", "puck-rl", "--policies", "cep,pid"], "unknown policies ['pid']"),
        (["eval", "puck-rl", "--rewards", "r4"], "unknown rewards ['r4']"),
        (["eval", "puck-rl", "--algos", "a2c"], "unknown algos ['a2c']"),
        (["eval", "puck-rl", "--seeds", "0"], "eval puck-rl: argument --seeds: must be an integer >= 1"),
        (["eval", "policy"], "mg eval policy takes a run's folder DIR or --agent NAME (one of them)"),
        (["eval", "grasp", "--models", "dif,gan"], "unknown models ['gan']"),
        (["eval", "grasp", "--objects", "all"], "eval grasp: argument --objects: invalid choice: 'all'"),
        (["eval", "grasp", "--checkpoint", "no.pt"], "no checkpoint file at no.pt"),
        (["bench", "grasp-sampling", "--checkpoint", "no.pt"], "no checkpoint file at no.pt"),
        (["eval", "pick", "--methods", "joint-vae"], "unknown methods ['joint-vae']"),
        (["eval", "pick", "--levels", "extreme"], "unknown levels ['extreme']"),
        (["eval", "pick", "--particles", "0"], "--particles must be integers >= 1, got '0'"),
        (["eval", "pick", "--decoupled-particles", "5,x"], "--decoupled-particles must be comma-separated integers"),
        (["eval", "pick", "--episodes", "0"], "eval pick: argument --episodes: must be an integer >= 1"),
        (["eval", "grasp", "--grasps-per-object", "0"], "eval grasp: argument --grasps-per-object: must be an"),
        (["train", "grasp-dif", "--out", "x", "--iterations", "0"], "train grasp-dif: argument --iterations: must be"),
        (["train", "grasp-dif"], "train grasp-dif: the following arguments are required: --out"),
    ],
)
def test_bad_arguments_are_usage_errors_before_any_work(argv, message, capsys):
    """The last line of stderr (argparse prints the usage first) says what is wrong, exit 2."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1].startswith(f"mg: error: {message}")


def test_a_cuda_device_on_a_machine_without_one_is_a_usage_error(capsys):
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has a CUDA device")
    with pytest.raises(SystemExit):
        main(["bench", "cep", "--device", "cuda"])
    expected = "mg: error: bench cep: argument --device: 'cuda': no cuda device on this machine"
    assert capsys.readouterr().err.splitlines()[-1] == expected


def test_every_env_has_its_policies_and_the_scripted_ones():
    from training.policies import policies_for
    from training.registry import mg_env_ids
    from training.runner import resolve_policy

    for env_id in mg_env_ids():
        names = policies_for(env_id)
        assert {"random", "hold"} <= set(names) and len(names) > 2, env_id
        for path in names.values():
            resolve_policy(path)  # importable


def test_record_writes_a_gif_of_every_tenth_step_and_a_strip(tmp_path, capsys):
    gif = tmp_path / "s2.gif"
    main(["record", "mg/S2VectorField-v0", "--steps", "30", "--every", "10", "--size", "64", "--out", str(gif)])
    assert "random in mg/S2VectorField-v0: did not succeed after 30 steps (0.30 s)" in capsys.readouterr().out
    assert iio.imread(gif, index=None).shape == (4, 64, 64, 3)  # reset state, steps 10, 20, 30
    assert iio.imread(gif.with_suffix(".png")).shape == (64, 4 * 64, 3)


def test_record_runs_cep_with_env_and_policy_arguments(tmp_path, capsys):
    gif = tmp_path / "cep.gif"
    env_kwargs, policy_kwargs = '{"scene": "one_obstacle"}', '{"particles": 20}'
    argv = ["--env-kwargs", env_kwargs, "--policy-kwargs", policy_kwargs, "--steps", "25", "--size", "48"]
    main(["record", "mg/CageReach-v0", "--policy", "cep", *argv, "--out", str(gif)])
    assert "cep in mg/CageReach-v0: did not succeed after 25 steps (0.10 s)" in capsys.readouterr().out
    assert iio.imread(gif, index=None).shape == (4, 48, 48, 3)  # reset state, steps 10, 20, the last (25)


def test_record_runs_the_s2_field_policy_to_the_goal(tmp_path, capsys):
    gif = tmp_path / "field.gif"
    main(["record", "mg/S2VectorField-v0", "--policy", "field", "--steps", "1000", "--size", "32", "--out", str(gif)])
    out = capsys.readouterr().out
    assert out.startswith("field in mg/S2VectorField-v0: succeeded after"), out


def test_bad_lists_are_rejected():
    with pytest.raises(ValueError, match="unknown methods"):
        parse_list("cep,mpc", ("cep", "rmp", "apf"), "methods")
    with pytest.raises(ValueError, match="unknown scenes"):
        parse_scenes("cage_3")
    assert parse_scenes("all")[-1] == "cage_2"


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_eval_lasa_s2_rows_figures_and_checkpoints(tmp_path):
    path = tmp_path / "lasa.json"
    main(
        [
            "eval",
            "lasa-s2",
            "--models",
            "bounded,coupling",
            "--shapes",
            "Angle",
            "--iterations",
            "20",
            "--radius",
            "2.0",
            "--json",
            str(path),
        ]
    )
    rows = read(path)
    meta = json.loads(path.read_text())["meta"]
    assert meta["radius"] == 2.0 and meta["iterations"] == {"bounded": 20, "coupling": 20}
    assert [(r["model"], r["shape"]) for r in rows] == [("bounded", "Angle"), ("coupling", "Angle")]
    assert all(
        set(r) == {"model", "shape", "mse", "area", "dtw", "instability_pct", "train_time_s", "diverged_at"}
        for r in rows
    )
    assert rows[0]["instability_pct"] == 0.0  # the bounded field is stable whatever its training
    out = tmp_path / "lasa"
    assert (out / "metrics.png").stat().st_size > 0 and (out / "antipode_Angle.png").stat().st_size > 0
    assert (out / "reproductions" / "Angle.png").stat().st_size > 0
    saved = sorted(p.name for p in (out / "checkpoints").iterdir())
    assert saved == [f"{m}_Angle{end}" for m in ("bounded", "coupling") for end in (".pt", "_reproductions.npy")]
    reproduced = np.load(out / "checkpoints" / "bounded_Angle_reproductions.npy")
    assert reproduced.shape == (3, 250, 2)  # the 3 demonstrations' roll-outs, in tangent coordinates


def test_eval_lasa_s2_trains_the_bounded_flow_1000_iterations_and_the_others_3000_by_default():
    iterations = lasa_s2_iterations(["bounded", "coupling", "kernel"], None)
    jobs = lasa_s2_jobs(["Angle", "Line"], 0, iterations, None)
    assert [(j.model, j.shape, j.iterations) for j in jobs[:3]] == [
        ("bounded", "Angle", 1000),
        ("coupling", "Angle", 3000),
        ("kernel", "Angle", 3000),
    ]
    assert {j.iterations for j in lasa_s2_jobs(["Angle"], 0, lasa_s2_iterations(["bounded"], 50), None)} == {50}


def test_eval_lasa_2d_rows(tmp_path):
    path = tmp_path / "lasa2d.json"
    main(["eval", "lasa-2d", "--shapes", "Line", "--iterations", "5", "--json", str(path)])
    (row,) = read(path)
    assert (row["model"], row["training"], row["shape"]) == ("iflow", "velocity", "Line")
    assert row["seds_velocity_error"] > 0 and row["mse"] > 0 and row["dtw"] > 0
    assert np.load(tmp_path / "lasa2d" / "reproductions" / "Line.npy").shape == (7, 100, 2)  # 7 demos' roll-outs
    assert (tmp_path / "lasa2d" / "reproductions.png").stat().st_size > 10_000


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_eval_pour_rows_figures_and_checkpoints(tmp_path, monkeypatch):
    monkeypatch.setenv("MG_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "pour.json"
    cells = ["--models", "se3-coupling,euler", "--starts", "close", "--scenarios", "normal,moving-target"]
    sizes = ["--demos", "2", "--held-out", "1", "--episodes", "1", "--iterations", "5"]
    main(["eval", "pour", *cells, *sizes, "--json", str(path)])
    rows = read(path)
    assert [(r["model"], r["start"], r["scenario"]) for r in rows] == [
        ("se3-coupling", "close", "normal"), ("se3-coupling", "close", "moving-target"),
        ("euler", "close", "normal"), ("euler", "close", "moving-target"),
    ]  # fmt: skip
    keys = {"model", "start", "scenario", "episodes", "success", "balls_mean", "collide", "train_time_s"}
    assert all(set(r) == keys and r["episodes"] == 1 and 0 <= r["balls_mean"] <= 4 for r in rows)
    out = tmp_path / "pour"
    assert (out / "pour_results.png").stat().st_size > 10_000 and (out / "demonstrations.png").stat().st_size > 10_000
    _, config = load_checkpoint(out / "checkpoints" / "euler.pt")
    assert config["space"] == "euler" and len(config["goal"]) == 6
    quality = json.loads(path.read_text())["meta"]["fit_quality"]
    assert [q["model"] for q in quality] == ["se3-coupling", "euler"] and all(q["held_out"] == 1 for q in quality)
    assert all(q["position_error_m"] >= 0 and 0 <= q["final_angle_rad"] <= np.pi for q in quality)


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_eval_peg_rows_figure_and_checkpoints_that_mg_record_replays(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MG_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "peg.json"
    argv = ["eval", "peg", "--models", "se2-mlp,config-space", "--data-fractions", "0.5,1", "--demos", "2"]
    main([*argv, "--episodes", "2", "--iterations", "5", "--json", str(path)])
    rows = read(path)
    assert [(r["model"], r["data_fraction"], r["demos"]) for r in rows] == [
        ("se2-mlp", 0.5, 1), ("se2-mlp", 1.0, 2), ("config-space", 0.5, 1), ("config-space", 1.0, 2),
    ]  # fmt: skip
    keys = {"model", "data_fraction", "demos", "episodes", "success", "collide", "train_time_s"}
    assert all(set(r) == keys and r["episodes"] == 2 and 0 <= r["success"] + r["collide"] <= 1 for r in rows)
    out = tmp_path / "peg"
    assert (out / "success_vs_data.png").stat().st_size > 0 and (out / "demonstrations.png").stat().st_size > 0
    checkpoint = out / "checkpoints" / "config-space_1.pt"
    gif = tmp_path / "peg.gif"
    policy_kwargs = json.dumps({"checkpoint": str(checkpoint)})
    main(
        [
            "record",
            "mg/SE2Peg-v0",
            "--policy",
            "field",
            "--policy-kwargs",
            policy_kwargs,
            "--steps",
            "20",
            "--out",
            str(gif),
        ]
    )
    assert iio.imread(gif, index=None).shape[0] == 3  # frames of steps 0, 10 and 20


def test_bench_iflow_rows_per_chart_model_and_batch(tmp_path):
    path = tmp_path / "iflow.json"
    main(["bench", "iflow", "--charts", "se2,se3", "--models", "mlp,bounded", "--batch", "1,4", "--calls", "2",
          "--rounds", "1", "--json", str(path)])  # fmt: skip
    rows = read(path)
    assert [(r["chart"], r["model"], r["batch"]) for r in rows] == [
        (c, m, b) for c in ("se2", "se3") for m in ("mlp", "bounded") for b in (1, 4)
    ]
    for row in rows:
        assert row["queries_per_s"] == pytest.approx(row["batch"] / (row["median_us"] * 1e-6))


def test_bench_iflow_times_the_compiled_snapshots_on_se2_and_se3_only(tmp_path):
    path = tmp_path / "iflow.json"
    main(["bench", "iflow", "--charts", "s2,se2,se3", "--models", "bounded-compiled,bounded-numpy", "--batch", "2",
          "--calls", "2", "--rounds", "1", "--json", str(path)])  # fmt: skip
    settings = [(r["chart"], r["model"]) for r in read(path)]
    assert settings == [("se2", "bounded-compiled"), ("se3", "bounded-compiled"), ("se3", "bounded-numpy")]


@pytest.mark.slow  # end to end, several seconds: .ci/run's second pass
def test_bench_grasp_sampling_rows(tmp_path):
    main(["bench", "grasp-sampling", "--grasps", "4,8", "--rounds", "1", "--json", str(tmp_path / "grasp.json")])
    document = json.loads((tmp_path / "grasp.json").read_text())
    settings = [(row["grasps"], row["steps"], row["device"], row["dtype"]) for row in document["rows"]]
    assert settings == [(g, 120, "cpu", dtype) for dtype in ("float32", "bfloat16") for g in (4, 8)]
    assert all(row["seconds"] > 0 for row in document["rows"])
    assert document["meta"]["checkpoint"].endswith("grasp_dif.pt") and "cpu_bf16" in document["meta"]


def test_bench_grasp_sampling_rejects_an_unknown_dtype(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", "grasp-sampling", "--dtypes", "float16"])
    assert exit_info.value.code == 2
    assert "mg: error: unknown dtypes ['float16']" in capsys.readouterr().err


@pytest.mark.slow  # end to end, several seconds: .ci/run's second pass
def test_eval_pick_rows_and_figure(tmp_path, one_torch_thread):
    out = tmp_path / "pick.json"
    args = ["--methods", "joint-dif,decoupled", "--particles", "5", "--decoupled-particles", "3", "--levels", "easy"]
    main(["eval", "pick", *args, "--episodes", "1", "--json", str(out)])
    rows = read(out)
    assert [(row["method"], row["particles"], row["level"], row["episodes"]) for row in rows] == [
        ("joint-dif", 5, "easy", 1),
        ("decoupled", 3, "easy", 1),
    ]
    assert all(0 <= row["success"] <= 1 and row["plan_time_s"] > 0 for row in rows)
    assert iio.imread(tmp_path / "pick" / "pick_results.png").ndim == 3
