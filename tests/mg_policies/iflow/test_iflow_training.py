"""Velocity-matching training, determinism, checkpoints, demonstration loading and checks."""

import numpy as np
import pytest
import torch

from mg_envs.lie import s2
from mg_policies.iflow import (
    BoundedFlow,
    KernelCouplingFlow,
    MLPVectorField,
    S2Chart,
    SE2Chart,
    StableVectorField,
    chart_velocities,
    fit,
    load_checkpoint,
    load_demos,
    save_checkpoint,
    training,
)

NORTH = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)


def curved_demos(rate=2.0, bend=0.5, points=120, dt=0.02):
    """Arcs on S² from a known stable field: x̂(t) = g⁻¹(e^{−rate·t} g(x̂₀)), g(u) = (u₁, u₂ + bend·u₁²)."""
    t = torch.arange(points, dtype=torch.float64) * dt
    decay = torch.exp(-rate * t)
    demos = []
    for a, b in [(2.0, 0.3), (1.5, -1.0), (-1.8, 0.8)]:
        u = torch.stack([decay * a, decay * (b + bend * a * a) - bend * (decay * a) ** 2], -1)
        demos.append(s2.exp_coords(NORTH, u).numpy())
    return demos


def small_field(seed=0):
    chart = S2Chart()
    return StableVectorField(chart, BoundedFlow(chart, hidden=32, seed=seed), speed_hidden=16, seed=seed).double()


@pytest.fixture(scope="module")
def trained():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # module-scoped: set up before the per-test one-thread fixture
    field = small_field()
    log = fit(field, curved_demos(), NORTH, dt=0.02, iterations=300, lr=1e-2, progress=False)
    torch.set_num_threads(threads)
    return field, log


def test_fit_reduces_the_velocity_error_by_a_large_factor(trained):
    _, log = trained
    assert len(log.losses) == 300 and log.seconds > 0
    assert log.mse_after < log.mse_before / 20


def test_same_seed_gives_identical_weights_and_another_seed_does_not():
    demos = curved_demos(points=30)

    def trained(seed):
        field = small_field()
        fit(field, demos, NORTH, dt=0.02, iterations=15, seed=seed, progress=False)
        return field.state_dict()

    first, again, other = trained(0), trained(0), trained(1)
    assert all(torch.equal(first[k], again[k]) for k in first)
    assert any(not torch.equal(first[k], other[k]) for k in first)


def diverging_kernel_fit(iterations):
    """A kernel-coupling field fitted with a learning rate its unbounded scales do not survive."""
    field = StableVectorField(S2Chart(), KernelCouplingFlow(2, features=16), speed_hidden=0)
    return field, fit(field, curved_demos(points=40), NORTH, dt=0.02, iterations=iterations, lr=0.09, progress=False)


def test_a_diverging_fit_stops_and_keeps_the_weights_of_its_best_snapshot(monkeypatch):
    monkeypatch.setattr(training, "SNAPSHOT_EVERY", 10)
    field, log = diverging_kernel_fit(1000)
    assert log.diverged_at is not None and len(log.losses) == log.diverged_at < 1000
    assert 0 < log.restored_from < log.diverged_at and log.restored_from % 10 == 0
    intervals = np.array(log.losses[: log.diverged_at // 10 * 10]).reshape(-1, 10).mean(1)
    assert np.argmin(intervals) == log.restored_from // 10  # the lowest mean of the 10 losses after it
    assert np.isfinite(log.mse_after)
    again, _ = diverging_kernel_fit(log.restored_from)  # the same fit stopped at that iteration
    assert all(torch.equal(a, b) for a, b in zip(field.state_dict().values(), again.state_dict().values()))


def test_a_fit_that_does_not_diverge_runs_every_iteration_and_says_so(trained):
    _, log = trained
    assert log.diverged_at is None and log.restored_from is None and len(log.losses) == 300


def test_fit_shows_a_progress_bar(capsys):
    fit(small_field(), curved_demos(points=10), NORTH, dt=0.02, iterations=3, progress=True)
    assert "iflow fit" in capsys.readouterr().err


@pytest.mark.parametrize(
    "field",
    [
        small_field(),
        StableVectorField(SE2Chart(half_extents=[0.5, 0.7]), KernelCouplingFlow(3, features=8), speed_hidden=0),
        MLPVectorField(S2Chart(), hidden=8),
    ],
    ids=["bounded-s2", "kernel-se2", "mlp-s2"],
)
def test_checkpoint_round_trip_gives_identical_velocities(tmp_path, generator, perturb, field):
    perturb(field, generator, 0.1)
    path = tmp_path / "runs" / "field.pt"  # a folder that does not exist yet
    save_checkpoint(path, field, {"shape": "curve", "dt": 0.02})
    payload = torch.load(path, weights_only=True)
    assert payload["config"] == {"shape": "curve", "dt": 0.02}
    loaded, config = load_checkpoint(path)
    assert config["shape"] == "curve" and type(loaded) is type(field)
    assert next(loaded.parameters()).dtype == next(field.parameters()).dtype
    chart = field.chart
    if isinstance(chart, S2Chart):
        x, goal = s2.random(32, generator), s2.random((), generator)
    else:
        goal = torch.eye(3, dtype=torch.float64)
        x = chart.exp(torch.randn(32, 3, generator=generator, dtype=torch.float64), goal)
    dtype = next(field.parameters()).dtype
    x, goal = x.to(dtype), goal.to(dtype)
    with torch.no_grad():
        assert torch.equal(loaded.velocity(x, goal), field.velocity(x, goal))


def test_checkpoint_config_must_be_plain_data(tmp_path):
    with pytest.raises(TypeError, match="plain"):
        save_checkpoint(tmp_path / "f.pt", small_field(), {"goal": torch.zeros(3)})


def test_chart_velocities_are_central_differences():
    demos = curved_demos(points=50)
    x_hat, v = chart_velocities(S2Chart(), demos, NORTH, dt=0.02)
    assert x_hat.shape == v.shape == (150, 2)
    u = S2Chart().log(torch.as_tensor(demos[0]), NORTH)
    torch.testing.assert_close(v[10], (u[11] - u[9]) / 0.04)


def test_bad_demonstrations_raise_clear_errors():
    chart, good = S2Chart(), curved_demos(points=20)
    with pytest.raises(ValueError, match="shape"):
        chart_velocities(chart, [np.zeros((20, 2))], NORTH, dt=0.1)
    with pytest.raises(ValueError, match="unit"):
        chart_velocities(chart, [2 * good[0]], NORTH, dt=0.1)
    with pytest.raises(ValueError, match="T >= 2"):
        chart_velocities(chart, [good[0][:1]], NORTH, dt=0.1)
    with pytest.raises(ValueError, match="non-empty list"):
        chart_velocities(chart, [], NORTH, dt=0.1)
    with pytest.raises(ValueError, match="non-empty list"):
        chart_velocities(chart, np.stack(good), NORTH, dt=0.1)
    with pytest.raises(ValueError, match="excluded"):
        chart_velocities(chart, [np.concatenate([good[0], [[0.0, 0.0, -1.0]]])], NORTH, dt=0.1)
    with pytest.raises(ValueError, match="dt"):
        chart_velocities(chart, good, NORTH, dt=0.0)
    with pytest.raises(ValueError, match="goal"):
        chart_velocities(chart, good, [0.0, 1.0], dt=0.1)
    with pytest.raises(ValueError, match="numeric"):
        chart_velocities(chart, [[["a", "b", "c"]] * 3], NORTH, dt=0.1)


def test_load_demos_reads_npy_object_arrays_and_npz(tmp_path):
    demos = curved_demos(points=20)
    np.save(tmp_path / "stacked.npy", np.stack(demos))
    assert [d.shape for d in load_demos(tmp_path / "stacked.npy")] == [(20, 3)] * 3
    ragged = np.empty(2, dtype=object)
    ragged[0], ragged[1] = demos[0], demos[1][:7]
    np.save(tmp_path / "ragged.npy", ragged, allow_pickle=True)
    with pytest.raises(ValueError, match="allow_pickle"):
        load_demos(tmp_path / "ragged.npy")
    assert [d.shape for d in load_demos(tmp_path / "ragged.npy", allow_pickle=True)] == [(20, 3), (7, 3)]
    np.savez(tmp_path / "demos.npz", demos[2], demos[0][:5])
    loaded = load_demos(tmp_path / "demos.npz")
    assert [d.shape for d in loaded] == [(20, 3), (5, 3)] and np.array_equal(loaded[0], demos[2])
    np.save(tmp_path / "single.npy", demos[0])
    with pytest.raises(ValueError, match=r"\(N, T, ...\)"):
        load_demos(tmp_path / "single.npy")
    with pytest.raises(ValueError, match=".npy or .npz"):
        load_demos(tmp_path / "demos.txt")


def test_trained_field_rolls_out_to_the_goal(trained):
    """From a demonstration's start the fitted field reaches the goal and V ends near 0."""
    field, _ = trained
    x = torch.as_tensor(curved_demos()[0][0])
    with torch.no_grad():
        for _ in range(400):
            x = field.chart.retract(x, field.velocity(x, NORTH), 0.02)
        assert s2.distance(x, NORTH) < 1e-2
        assert field.lyapunov(x, NORTH) < 1e-3
