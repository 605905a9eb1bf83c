"""The compiled (numba) path of a CEP control step: the leaves' experts, the particles' scores
and the sampling optimiser of Alg. 6 in one call, for the reaching and the puck-hitting CEPs.

It is the numpy path of `mg_policies.cep.leaves`, `composition` and
`mg_policies.common.sampling` written as loops, where numpy's per-operation overhead (a few
µs each, some sixty operations a step) was the cost of a step. The experts are stacked as
there: quadratic rows A (goal g, weight w per row) and one-sided bound rows B a >= l, so a
particle a scores E(a) = −Σ_k w_k (A_k a − g_k)² and violates by Σ_b max(l_b − B_b a, 0)
(`ComposedEnergy.score`). The noise comes in from the controller's torch generator, drawn as
the numpy path draws it, so both paths sample the same particles; their actions agree
bitwise under CEM and to rounding under RWR (`tests/mg_policies/cep/test_compiled_cep.py`).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import torch

from mg_envs.robots import Robot
from mg_policies.arm.compiled_kinematics import chain_arrays, chain_of, robot_kinematics
from mg_policies.common.sampling import OptimiserConfig

CEM, RWR = 0, 1


def compiled_config(config: OptimiserConfig) -> np.ndarray:
    """`config` as the compiled optimiser reads it: (method, elite count, temperature,
    smoothing, initial std)."""
    method = CEM if config.method == "cem" else RWR
    return np.array([method, config.elite_count, config.temperature, config.smoothing, config.initial_std], dtype=float)


class OptimiserInputs:
    """A compiled optimisation's inputs that come from its `OptimiserConfig`, for actions of
    n dimensions: the noise buffer and `compiled_config`, rebuilt when the config changes."""

    def __init__(self, n: int):
        self.n = n
        self._optimiser: OptimiserConfig | None = None

    def __call__(self, optimiser: OptimiserConfig, generator: torch.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(this step's noise, drawn from `generator`; `compiled_config(optimiser)`)."""
        if optimiser is not self._optimiser:
            self._optimiser, self._config, self._noise = optimiser, compiled_config(optimiser), Noise(optimiser, self.n)
        return self._noise.draw(generator), self._config


class CompiledStep:
    """What a controller's compiled step keeps between calls: its robot's chain, the action's
    buffer and its optimiser's inputs."""

    def __init__(self, robot: Robot):
        self.chain_arrays = chain_arrays(chain_of(robot))
        self.best = np.empty(robot.nv)
        self.optimiser_inputs = OptimiserInputs(robot.nv)


def stacked_inputs(steps: list[CompiledStep], controllers: list) -> tuple[np.ndarray, np.ndarray]:
    """(every controller's noise for this step, stacked (N, steps, particles, n); their shared
    `compiled_config`), each drawn from its own generator as it would alone."""
    inputs = [step.optimiser_inputs(c.optimiser, c.generator) for step, c in zip(steps, controllers)]
    return np.stack([noise for noise, _ in inputs]), inputs[0][1]


class Noise:
    """The N(0, I) draws (steps, particles, n) of one optimisation, drawn as `sampling.optimise`
    draws them (one (particles, n) `torch.randn` per step, in order; in float32 under
    `fast_noise`, which the kernels widen exactly as the numpy path does) from the same
    generator, into one buffer that numpy and torch share."""

    def __init__(self, config: OptimiserConfig, n: int):
        dtype = torch.float32 if config.fast_noise else torch.float64
        self.tensor = torch.empty((config.steps, config.particles, n), dtype=dtype)
        self.array = self.tensor.numpy()

    def draw(self, generator: torch.Generator) -> np.ndarray:
        for step in self.tensor:
            step.normal_(generator=generator)  # torch.randn's own fill
        return self.array


# --- the optimiser (Eqs. 4.17-4.19) -----------------------------------------------------------
@numba.njit(cache=True)
def _score(particles, rows, goal, weight, n_quadratic, bound_rows, lower, n_bounds, energy, violation):
    """`ComposedEnergy.score`: every particle's energy and violation, into the outputs; the
    particles reach every task space by one matrix product."""
    quadratic = particles @ np.ascontiguousarray(rows[:n_quadratic].T)
    bound = particles @ np.ascontiguousarray(bound_rows[:n_bounds].T)
    for i in range(particles.shape[0]):
        total = 0.0
        for k in range(n_quadratic):
            residual = quadratic[i, k] - goal[k]
            total -= weight[k] * residual * residual
        energy[i] = total
        total = 0.0
        for b in range(n_bounds):  # branch-free: the same sum as adding only the positive terms
            total += max(lower[b] - bound[i, b], 0.0)
        violation[i] = total


@numba.njit(cache=True)
def _ranking_keys(energy, violation, key):
    """`sampling.ranking_key`: the energy of feasible particles (−inf for the others), or,
    when none is feasible, minus the violation."""
    any_feasible = False
    for i in range(energy.shape[0]):
        any_feasible = any_feasible or violation[i] <= 0.0
    for i in range(energy.shape[0]):
        if any_feasible:
            key[i] = energy[i] if violation[i] <= 0.0 else -np.inf
        else:
            key[i] = -violation[i]


@numba.njit(cache=True)
def _refit(particles, key, method, elite_count, temperature, mean, std):
    """`sampling.refit`: the Gaussian fitted to the elites (CEM) or to all particles by
    reward-weighted regression (RWR), into mean and std."""
    count, n = particles.shape
    if method == CEM:
        order = np.argsort(-key, kind="mergesort")[:elite_count]  # stable, as the numpy path
        for j in range(n):
            total = 0.0
            for i in order:
                total += particles[i, j]
            mean[j] = total / elite_count
            spread = 0.0
            for i in order:
                spread += (particles[i, j] - mean[j]) ** 2
            std[j] = math.sqrt(spread / elite_count)
        return
    finite, centre = 0, 0.0
    for i in range(count):
        if math.isfinite(key[i]):
            finite += 1
            centre += key[i]
    finite = max(finite, 1)
    centre /= finite
    spread = 0.0
    for i in range(count):
        if math.isfinite(key[i]):
            spread += (key[i] - centre) ** 2
    spread = max(math.sqrt(spread / finite), 1e-12)
    logits = temperature * key / spread
    weights = np.exp(logits - logits.max())
    weights /= weights.sum()
    for j in range(n):
        mean[j] = 0.0
        for i in range(count):
            mean[j] += weights[i] * particles[i, j]
        second = 0.0
        for i in range(count):
            second += weights[i] * (particles[i, j] - mean[j]) ** 2
        std[j] = math.sqrt(second)


@numba.njit(cache=True)
def optimise(rows, goal, weight, n_quadratic, bound_rows, lower, n_bounds, box_low, box_high, noise, config, best):
    """`sampling.optimise` over the stacked experts: the best particle into `best`; returns
    whether it is feasible. `noise` (steps, particles, n) are the N(0, I) draws of each step,
    `config` (method, elite count, temperature, smoothing, initial std)."""
    steps, count, n = noise.shape
    method, elite_count = int(config[0]), int(config[1])
    temperature, smoothing, initial_std = config[2], config[3], config[4]
    mean, std = np.zeros(n), np.empty(n)
    fitted_mean, fitted_std = np.empty(n), np.empty(n)
    for j in range(n):
        std[j] = (initial_std / 2) * (box_high[j] - box_low[j])
    particles = np.empty((count, n))
    energy, violation, key = np.empty(count), np.empty(count), np.empty(count)
    best_energy, best_violation = np.empty(steps), np.empty(steps)
    winners = np.empty((steps, n))
    for iteration in range(steps):
        for i in range(count):
            for j in range(n):
                value = std[j] * noise[iteration, i, j] if iteration == 0 else mean[j] + std[j] * noise[iteration, i, j]
                particles[i, j] = min(max(value, box_low[j]), box_high[j])
        _score(particles, rows, goal, weight, n_quadratic, bound_rows, lower, n_bounds, energy, violation)
        _ranking_keys(energy, violation, key)
        index = np.argmax(key)
        winners[iteration] = particles[index]
        best_energy[iteration], best_violation[iteration] = energy[index], violation[index]
        if iteration == steps - 1:
            break
        _refit(particles, key, method, elite_count, temperature, fitted_mean, fitted_std)
        for j in range(n):
            mean[j] = smoothing * mean[j] + (1 - smoothing) * fitted_mean[j]
            std[j] = smoothing * std[j] + (1 - smoothing) * fitted_std[j]
    final_key = np.empty(steps)
    _ranking_keys(best_energy, best_violation, final_key)
    index = np.argmax(final_key)
    best[:] = winners[index]
    return best_violation[index] <= 0.0


# --- the leaves' state halves (App. A.4.1) -------------------------------------------------------
@numba.njit(cache=True)
def _times_vector(matrix, vector):
    """matrix @ vector, as a loop (numba's `@` calls BLAS, slower on a few elements)."""
    out = np.zeros(matrix.shape[0])
    for r in range(matrix.shape[0]):
        for c in range(matrix.shape[1]):
            out[r] += matrix[r, c] * vector[c]
    return out


@numba.njit(cache=True)
def _matmul(left, right):
    """left @ right, as a loop."""
    out = np.zeros((left.shape[0], right.shape[1]))
    for r in range(left.shape[0]):
        for k in range(left.shape[1]):
            for c in range(right.shape[1]):
                out[r, c] += left[r, k] * right[k, c]
    return out


@numba.njit(cache=True)
def _add_target_leaf(x, xdot, jacobian, x_goal, weight, dt, alpha, rows, goal, weights, start):
    """`leaves.target_position` (Eqs. A.29-A.33) as rows start..start+3; returns the next row."""
    d0, d1, d2 = x_goal[0] - x[0], x_goal[1] - x[1], x_goal[2] - x[2]
    distance = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    scale = min(1.0, alpha / distance) if distance > 0 else 0.0
    offset = (d0 * scale, d1 * scale, d2 * scale)
    for r in range(3):
        rows[start + r] = jacobian[r]
        goal[start + r] = 2.0 / dt**2 * ((x[r] + offset[r]) - x[r] - dt * xdot[r])
        weights[start + r] = weight
    return start + 3


@numba.njit(cache=True)
def _add_joint_velocity_leaf(qdot, weight, dt, rows, goal, weights, start):
    """`leaves.joint_velocity` (Eqs. A.50-A.52): rows I, goal −q̇ / dt."""
    n = qdot.shape[0]
    for j in range(n):
        rows[start + j] = 0.0
        rows[start + j, j] = 1.0
        goal[start + j] = -qdot[j] / dt
        weights[start + j] = weight
    return start + n


@numba.njit(cache=True)
def _add_joint_limit_bounds(q, qdot, q_lower, q_upper, dt, bound_rows, lower, start):
    """`leaves.joint_limits` (Eqs. A.47-A.49) as one-sided rows: I a >= l, then −I a >= −u."""
    n = q.shape[0]
    for j in range(n):
        bound_rows[start + j] = 0.0
        bound_rows[start + j, j] = 1.0
        lower[start + j] = 2.0 / dt**2 * (q_lower[j] - q[j] - dt * qdot[j])
        bound_rows[start + n + j] = 0.0
        bound_rows[start + n + j, j] = -1.0
        lower[start + n + j] = -(2.0 / dt**2 * (q_upper[j] - q[j] - dt * qdot[j]))
    return start + 2 * n


@numba.njit(cache=True)
def acceleration_box(qdot, max_acceleration, velocity_limits, control_dt, low, high):
    """`mg_policies.arm.reach.acceleration_box`, into low and high."""
    for j in range(qdot.shape[0]):
        low[j] = max(-max_acceleration[j], (-velocity_limits[j] - qdot[j]) / control_dt)
        high[j] = min(max_acceleration[j], (velocity_limits[j] - qdot[j]) / control_dt)


@numba.njit(cache=True)
def _log3(rotation, out):
    """θ = Log(R) (pinocchio's `log3`), into out; returns the angle |θ|."""
    trace = rotation[0, 0] + rotation[1, 1] + rotation[2, 2]
    cosine = min(max(0.5 * (trace - 1.0), -1.0), 1.0)
    angle = math.acos(cosine)
    v0, v1, v2 = rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]
    if angle < 1e-4:
        factor = 0.5 * (1.0 + angle * angle / 6.0)  # θ / (2 sin θ), to second order
    elif math.pi - angle > 1e-4:
        factor = angle / (2.0 * math.sin(angle))
    else:  # near π the antisymmetric part vanishes: the axis from the symmetric part, its sign from v
        for r in range(3):
            value = (rotation[r, r] - cosine) / (1.0 - cosine)
            out[r] = angle * math.sqrt(max(value, 0.0))
        signs = np.array([v0, v1, v2])
        largest = np.argmax(np.abs(out))
        # the off-diagonal symmetric entries give the other components' signs relative to the largest
        for r in range(3):
            if r != largest:
                symmetric = rotation[r, largest] + rotation[largest, r]
                if symmetric < 0:
                    out[r] = -out[r]
        if signs[largest] < 0:
            out *= -1.0
        return angle
    out[0], out[1], out[2] = factor * v0, factor * v1, factor * v2
    if angle < 1e-4:  # acos loses the small angle (cos θ rounds to 1); the vector keeps it
        return math.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2)
    return angle


@numba.njit(cache=True)
def _jlog3(angle, log, out):
    """pinocchio's `Jlog3` (J_r⁻¹ of SO(3)) at θ = log (|θ| = angle), into out (3, 3)."""
    if angle < 1e-4:
        alpha = 1.0 / 12.0 + angle * angle / 720.0
        diagonal = 0.5 * (2.0 - angle * angle / 6.0)
    else:
        st, ct = math.sin(angle), math.cos(angle)
        st_1mct = st / (1.0 - ct)
        alpha = 1.0 / (angle * angle) - st_1mct / (2.0 * angle)
        diagonal = 0.5 * (angle * st_1mct)
    for r in range(3):
        for c in range(3):
            out[r, c] = alpha * log[r] * log[c]
        out[r, r] += diagonal
    half = 0.5 * log
    out[0, 1] -= half[2]
    out[0, 2] += half[1]
    out[1, 0] += half[2]
    out[1, 2] -= half[0]
    out[2, 0] -= half[1]
    out[2, 1] += half[0]


# --- reaching through obstacles (Sec. 4.5.2; `mg_policies.cep.reach`) ----------------------------
@numba.njit(cache=True)
def reach_step(
    q, qdot, noise, config,
    chain,
    sphere_radii, obstacle_centers, obstacle_radii, target_position, has_rotation, target_rotation,
    energies, max_acceleration, velocity_limits, control_dt, q_lower, q_upper, best,
):  # fmt: skip
    """`CEPReachController.joint_acceleration`: the best acceleration into `best`; returns
    whether it is feasible. `energies`: `ReachEnergies` (horizon, target metric and alpha,
    orientation metric and alpha, velocity metric, obstacle margin)."""
    dt, target_metric, target_alpha = energies[0], energies[1], energies[2]
    orientation_metric, orientation_alpha, velocity_metric, margin = energies[3], energies[4], energies[5], energies[6]
    ee, jacobian, centers, sphere_jacobians = robot_kinematics(q, chain)  # Robot.kinematics
    n, spheres, obstacles = q.shape[0], centers.shape[0], obstacle_centers.shape[0]
    twist = _times_vector(jacobian, qdot)
    # quadratic leaves: target position, joint velocity, target orientation
    rows, goal, weight = np.empty((n + 6, n)), np.empty(n + 6), np.empty(n + 6)
    count = _add_target_leaf(
        ee[:3, 3], twist[:3], jacobian[:3], target_position, target_metric * dt**4 / 4.0, dt, target_alpha,
        rows, goal, weight, 0,
    )  # fmt: skip
    count = _add_joint_velocity_leaf(qdot, velocity_metric * dt**2, dt, rows, goal, weight, count)
    if has_rotation:  # orientation_error: θ = Log(R_gᵀ R), θ̇ = J_l⁻¹(θ) R_gᵀ ω
        relative = _matmul(target_rotation.T, ee[:3, :3])
        theta, jlog = np.empty(3), np.empty((3, 3))
        _jlog3(_log3(relative, theta), theta, jlog)
        to_theta = _matmul(jlog.T, target_rotation.T)
        theta_dot = _times_vector(to_theta, twist[3:])
        count = _add_target_leaf(
            theta, theta_dot, _matmul(to_theta, jacobian[3:]), np.zeros(3), orientation_metric * dt**4 / 4.0, dt,
            orientation_alpha, rows, goal, weight, count,
        )  # fmt: skip
    # bound leaves: the sphere pairs an admissible acceleration can break (obstacle_pairs), joint limits
    bound_rows, lower = np.empty((spheres * obstacles + 2 * n, n)), np.empty(spheres * obstacles + 2 * n)
    bounds = 0
    for s in range(spheres):
        sphere_jacobian = sphere_jacobians[s]
        velocity = _times_vector(sphere_jacobian, qdot)
        reach = 0.0  # sphere_reach
        for j in range(n):
            x, y, z = sphere_jacobian[0, j], sphere_jacobian[1, j], sphere_jacobian[2, j]
            reach += math.sqrt(x * x + y * y + z * z) * max_acceleration[j]
        # beyond alpha + dt |v| + dt² reach / 2 no admissible acceleration breaks a pair's bound
        # (|rate| <= |v|): such pairs skip the exact test below, with a margin for rounding
        speed = math.sqrt(velocity[0] ** 2 + velocity[1] ** 2 + velocity[2] ** 2)
        reach_distance = (dt * speed + 0.5 * dt * dt * reach) * (1.0 + 1e-9) + 1e-9
        for o in range(obstacles):
            x = centers[s, 0] - obstacle_centers[o, 0]
            y = centers[s, 1] - obstacle_centers[o, 1]
            z = centers[s, 2] - obstacle_centers[o, 2]
            far = (sphere_radii[s] + obstacle_radii[o] + margin) * (1.0 + 1e-9) + reach_distance
            if x * x + y * y + z * z > far * far:
                continue
            distance = math.sqrt(x * x + y * y + z * z)
            rate = (x * velocity[0] + y * velocity[1] + z * velocity[2]) / distance
            alpha = sphere_radii[s] + obstacle_radii[o] + margin
            bound = 2.0 / dt**2 * (alpha - distance - dt * rate)
            if bound > -reach:  # a pair whose bound no admissible acceleration can break is left out
                x, y, z = x / distance, y / distance, z / distance
                for j in range(n):
                    row = x * sphere_jacobian[0, j] + y * sphere_jacobian[1, j] + z * sphere_jacobian[2, j]
                    bound_rows[bounds, j] = row
                lower[bounds] = bound
                bounds += 1
    bounds = _add_joint_limit_bounds(q, qdot, q_lower, q_upper, dt, bound_rows, lower, bounds)
    low, high = np.empty(n), np.empty(n)
    acceleration_box(qdot, max_acceleration, velocity_limits, control_dt, low, high)
    return optimise(rows, goal, weight, count, bound_rows, lower, bounds, low, high, noise, config, best)


# --- hitting a puck (Sec. 4.5.3; `mg_policies.cep.puck`) ----------------------------------------
@numba.njit(cache=True)
def _table_distance(point, center, half, direction):
    """`puck.table_distance` of one point: its signed distance to the table's box (returned) and
    the unit direction away from it (into `direction`)."""
    q, local = np.empty(3), np.empty(3)
    outside_norm, largest = 0.0, 0
    for r in range(3):
        local[r] = point[r] - center[r]
        q[r] = abs(local[r]) - half[r]
        outside_norm += max(q[r], 0.0) ** 2
        if q[r] > q[largest]:
            largest = r
    outside_norm = math.sqrt(outside_norm)
    for r in range(3):
        sign = -1.0 if local[r] < 0 else 1.0
        if outside_norm > 0:
            direction[r] = sign * max(q[r], 0.0) / max(outside_norm, 1e-12)
        else:
            direction[r] = sign if r == largest else 0.0
    return outside_norm + min(q[largest], 0.0)


@numba.njit(cache=True)
def puck_step(
    q, qdot, noise, config,
    chain,
    sphere_radii, tip_offset, mallet_points, mallet_radius, table_center, table_half, table_top, attractor, psi,
    energies, max_acceleration, velocity_limits, control_dt, q_lower, q_upper, best,
):  # fmt: skip
    """`PuckCEPController.joint_acceleration` for the attractor point `attractor` and the
    desired tip velocity ψ: the best acceleration into `best`; returns whether it is feasible.
    `energies`: `PuckEnergies` (horizon, tracking metric, attractor metric and alpha,
    velocity metric, table margin)."""
    dt, tracking_metric, attractor_metric, attractor_alpha = energies[0], energies[1], energies[2], energies[3]
    velocity_metric, table_margin = energies[4], energies[5]
    # tip_state: the flange, the spheres, the points along the mallet
    ee, jacobian, centers, sphere_jacobians = robot_kinematics(q, chain)
    n, spheres, mallet = q.shape[0], centers.shape[0], mallet_points.shape[0]
    along = _times_vector(ee[:3, :3], tip_offset[:3, 3])
    points = spheres + mallet
    bound_rows, lower = np.empty((points + 2 * n, n)), np.empty(points + 2 * n)
    direction = np.empty(3)
    for s in range(spheres):  # the arm's spheres: their distance to the table's box
        distance = _table_distance(centers[s], table_center, table_half, direction)
        row = bound_rows[s]
        for j in range(n):
            row[j] = (
                direction[0] * sphere_jacobians[s, 0, j]
                + direction[1] * sphere_jacobians[s, 1, j]
                + direction[2] * sphere_jacobians[s, 2, j]
            )
        lower[s] = 2.0 / dt**2 * ((sphere_radii[s] + table_margin) - distance - dt * _dot(row, qdot))
    tip_jacobian, tip = np.empty((3, n)), np.empty(3)
    for m in range(mallet):  # points along the mallet: their height over the table's top
        lever = mallet_points[m] * along
        for j in range(n):  # J_p = J_v − [r]× J_ω
            tip_jacobian[0, j] = jacobian[0, j] - (lever[1] * jacobian[5, j] - lever[2] * jacobian[4, j])
            tip_jacobian[1, j] = jacobian[1, j] - (lever[2] * jacobian[3, j] - lever[0] * jacobian[5, j])
            tip_jacobian[2, j] = jacobian[2, j] - (lever[0] * jacobian[4, j] - lever[1] * jacobian[3, j])
        for r in range(3):
            tip[r] = ee[r, 3] + lever[r]
        row = bound_rows[spheres + m]
        row[:] = tip_jacobian[2]
        distance = tip[2] - table_top
        lower[spheres + m] = 2.0 / dt**2 * ((mallet_radius + table_margin) - distance - dt * _dot(row, qdot))
    bounds = _add_joint_limit_bounds(q, qdot, q_lower, q_upper, dt, bound_rows, lower, points)
    # the quadratic leaves: tracking ψ, the puck attractor, joint-velocity damping (tip: the last point)
    tip_velocity = _times_vector(tip_jacobian, qdot)
    rows, goal, weight = np.empty((n + 6, n)), np.empty(n + 6), np.empty(n + 6)
    for r in range(3):
        rows[r] = tip_jacobian[r]
        goal[r] = (psi[r] - tip_velocity[r]) / dt
        weight[r] = tracking_metric * dt**2
    count = _add_target_leaf(
        tip, tip_velocity, tip_jacobian, attractor, attractor_metric * dt**4 / 4.0, dt, attractor_alpha,
        rows, goal, weight, 3,
    )  # fmt: skip
    count = _add_joint_velocity_leaf(qdot, velocity_metric * dt**2, dt, rows, goal, weight, count)
    low, high = np.empty(n), np.empty(n)
    acceleration_box(qdot, max_acceleration, velocity_limits, control_dt, low, high)
    return optimise(rows, goal, weight, count, bound_rows, lower, bounds, low, high, noise, config, best)


@numba.njit(cache=True)
def _dot(a, b):
    total = 0.0
    for i in range(a.shape[0]):
        total += a[i] * b[i]
    return total


# --- many envs in one call (`mg_policies.vector`) ----------------------------------------------
@numba.njit(cache=True)
def reach_steps(
    qs, qdots, noises, config,
    chain,
    sphere_radii, obstacle_centers, obstacle_radii, target_positions, has_rotation, target_rotation,
    energies, max_accelerations, velocity_limits, control_dt, q_lower, q_upper, bests,
):  # fmt: skip
    """`reach_step` of each env i (row i of qs, qdots, noises, target_positions, energies,
    max_accelerations, bests) in one scene, with one optimiser; returns the feasibility of each."""
    feasible = np.empty(qs.shape[0], dtype=np.bool_)
    for i in range(qs.shape[0]):
        feasible[i] = reach_step(
            qs[i], qdots[i], noises[i], config, chain, sphere_radii, obstacle_centers, obstacle_radii,
            target_positions[i], has_rotation, target_rotation, energies[i], max_accelerations[i], velocity_limits,
            control_dt, q_lower, q_upper, bests[i],
        )  # fmt: skip
    return feasible


@numba.njit(cache=True)
def puck_steps(
    qs, qdots, noises, config,
    chain,
    sphere_radii, tip_offset, mallet_points, mallet_radius, table_center, table_half, table_top, attractors, psis,
    energies, max_accelerations, velocity_limits, control_dt, q_lower, q_upper, bests,
):  # fmt: skip
    """`puck_step` of each env i (row i of qs, qdots, noises, attractors, psis, energies,
    max_accelerations, bests), with one optimiser; returns the feasibility of each."""
    feasible = np.empty(qs.shape[0], dtype=np.bool_)
    for i in range(qs.shape[0]):
        feasible[i] = puck_step(
            qs[i], qdots[i], noises[i], config, chain, sphere_radii, tip_offset, mallet_points, mallet_radius,
            table_center, table_half, table_top, attractors[i], psis[i], energies[i], max_accelerations[i],
            velocity_limits, control_dt, q_lower, q_upper, bests[i],
        )  # fmt: skip
    return feasible
