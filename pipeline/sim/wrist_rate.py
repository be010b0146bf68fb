"""A wrist (or hand) sensor in the simulator, and the joint tremor torque that gives a recorded wrist tremor.

**The sensor's angular rate.** A sensor fixed on a segment turns with it: its angular rate is the
segment's, ω = A(q)·q̇ (rad/s, torso frame), where the columns of A(q) [3, 7] are the unit axes
(``pipeline.sim.kinematics.forward_kinematics``) at pose q of the joints that move the segment, 0
for the others. A wrist band (segment ``wrist``) sits on the distal forearm and moves with SFE …
FPS; a sensor on the back of the hand (``hand``) also with WFE and WRUD. In the sensor's frame
(mounted as the segment's frame) the rate is R(q)ᵀ·ω; its magnitude, all the wrist path reads
(``pipeline.tremor.wrist`` sums the three axes' spectra and envelopes), is the same in any frame.

**Its response to a tremor torque.** The free arm (the twin without exoskeleton,
``pipeline.sim.plant``) is stepped exactly with the torque held over each step of dt s:
x[k+1] = Ad·x[k] + Bd·τ[k], x = [q, q̇] (``anatomy.zoh_discretise``). A sampled torque
τ[k] = Re(τ̂·e^{jωk·dt}) at f = ω/2π gives in steady state x̂ = (e^{jω·dt}·1 − Ad)⁻¹·Bd·τ̂, whose
rate rows V(f) [7, 7] (rad/s per N·m) are the joint rates the simulation samples (at 40 Hz and
5 Hz they are up to 7 % above the continuous jω·H(f), ``anatomy.frequency_response``), and the
sensor's rate ω̂ = W(q, f)·τ̂ with W = A(q)·V(f) [3, 7], at the reference pose q (the deviation
is a fraction of a degree).

**The torque for a recorded rate** (``place_wrist_tremor``). A wrist-path patient's fundamental
has the angular-rate amplitude Ω (mean envelope, rad/s) at f1. One sensor cannot tell how the
joints share it, so each of the n tremor axes i carries an equal share of its mean square: the
fundamental's torque amplitude on axis i is

    T_i = Ω / (√n · g_i(f1)),   g_i(f)² = mean over the reference poses of |W(q_p, f)[:, i]|²,

and the simulated sensor's rate amplitude is Ω: exactly for one tremor axis (but for the poses'
spread of g_i), in mean square over the axes' independent random phases for several. The torque's
harmonic ratio is the recorded rate's scaled by the arm's gains, r_τ = r_ω·Ω/G(f2) with
G(f)² = Σ_i T_i²·g_i(f)² (``DEFAULT_HARMONIC_RATIO`` where no harmonic was found). Assumed: the
nominal anatomy (an episode's randomised anatomy scales the response by its own factors), the
linear model about the reference pose, the sensor rigid on its segment, and no tremor torque on
joints that are not tremor axes.

``free_arm_sensor(env, segment)`` reads the sensor off one zero-force episode of every env of a
vector environment (what the test and bench/wrist.py run the wrist path on).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.arm import JOINTS
from pipeline.sim.anatomy import zoh_discretise
from pipeline.sim.kinematics import MOVES, forward_kinematics
from pipeline.sim.tremor import DEFAULT_HARMONIC_RATIO, PatientTremor

#: The kinematics body (``pipeline.sim.kinematics.BODIES``) a sensor on each segment turns with.
SEGMENT_BODY = {"wrist": 2, "hand": 3}  # the forearm, the hand


def _body(segment: str) -> int:
    if segment not in SEGMENT_BODY:
        raise ValueError(f"no simulated sensor on segment {segment!r}; expected one of {', '.join(SEGMENT_BODY)}")
    return SEGMENT_BODY[segment]


def rate_matrix(q: np.ndarray, segment: str) -> np.ndarray:
    """A(q) [N, 3, 7]: the joint axes (torso frame) of the joints that move ``segment``, 0 for the others."""
    pose = forward_kinematics(np.asarray(q, dtype=float).reshape(-1, len(JOINTS)))
    return pose.axis.transpose(0, 2, 1) * MOVES[_body(segment)]


def segment_rate(q: np.ndarray, qd: np.ndarray, segment: str, sensor_frame: bool = False) -> np.ndarray:
    """[N, 3] rad/s: the angular rate of a sensor on ``segment`` at poses q [N, 7] (rad) and joint
    rates qd [N, 7] (rad/s), in the torso frame or, with ``sensor_frame``, in the segment's."""
    q = np.asarray(q, dtype=float).reshape(-1, len(JOINTS))
    omega = np.einsum("nij,nj->ni", rate_matrix(q, segment), np.asarray(qd, dtype=float).reshape(q.shape))
    if not sensor_frame:
        return omega
    rotation = forward_kinematics(q).rotation[:, _body(segment)]  # body -> torso
    return np.einsum("nji,nj->ni", rotation, omega)


def velocity_response(anatomy: tuple[np.ndarray, np.ndarray, np.ndarray], freq_hz: float, dt: float) -> np.ndarray:
    """V [7, 7] complex (rad/s per N·m): the sampled joint rates' steady-state response to a sampled
    torque at ``freq_hz`` held over steps of ``dt`` s (module docstring)."""
    phi = zoh_discretise(*anatomy, dt)
    n = phi.shape[0]
    x = np.linalg.solve(np.exp(1j * 2 * np.pi * freq_hz * dt) * np.eye(n) - phi[:, :n], phi[:, n:])
    return x[len(JOINTS):]


def rate_gains(freq_hz: float, anatomy: tuple[np.ndarray, np.ndarray, np.ndarray], poses: np.ndarray,
               segment: str, dt: float) -> np.ndarray:
    """g [7] (rad/s per N·m): the RMS over ``poses`` [P, 7] of |W(q_p, f)[:, i]|, the sensor's rate
    amplitude per unit torque amplitude on joint i at ``freq_hz`` (module docstring)."""
    w = rate_matrix(poses, segment) @ velocity_response(anatomy, freq_hz, dt)  # [P, 3, 7]
    return np.sqrt(np.mean(np.sum(np.abs(w) ** 2, axis=1), axis=0))


def place_wrist_tremor(patient: PatientTremor, mask: np.ndarray, anatomy: tuple[np.ndarray, np.ndarray, np.ndarray],
                       poses: np.ndarray, dt: float) -> PatientTremor:
    """``patient`` (a wrist patient) with its fundamental's torque amplitude (N·m) on the tremor axes
    of ``mask`` [7] and the torque's harmonic ratio (module docstring); ``poses`` [P, 7] rad the
    reference poses, ``anatomy`` the nominal (I, D, K), ``dt`` the simulation's step (s)."""
    if patient.wrist is None:
        raise ValueError(f"{patient.subject}: not a wrist patient (its torque is the identified one)")
    axes = [j for j, m in enumerate(np.asarray(mask, dtype=bool)) if m]
    g1 = rate_gains(patient.frequency_hz, anatomy, poses, patient.wrist.segment, dt)[axes]
    g2 = rate_gains(patient.harmonic_hz, anatomy, poses, patient.wrist.segment, dt)[axes]
    if not (g1 > 0).all():
        raise ValueError(f"{patient.subject}: tremor axis {JOINTS[axes[int(np.argmin(g1))]]} does not turn the "
                         f"{patient.wrist.segment} sensor")
    omega = np.deg2rad(patient.wrist.amplitude_deg_s)
    torque = omega / (np.sqrt(len(axes)) * g1)
    gain2 = np.sqrt(np.sum((torque * g2) ** 2))
    ratio_rate = patient.wrist.harmonic_ratio_rate
    ratio = ratio_rate * omega / gain2 if ratio_rate is not None and gain2 > 0 else DEFAULT_HARMONIC_RATIO
    return dataclasses.replace(patient, axes=tuple(JOINTS[j] for j in axes),
                               torque_nm={JOINTS[j]: float(t) for j, t in zip(axes, torque)}, harmonic_ratio=float(ratio))


def free_arm_sensor(env, segment: str, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(t [T] s, ω [N, T, 3] rad/s, sensor frame): one episode of every env of the vector env
    ``env`` (``pipeline.sim.vector_env.TremorExoVectorEnv``, reset with ``seed``) under zero cable
    force, the rate of a sensor on ``segment`` from the arm's pose and joint rates (reference plus
    deviation) at every step; T the steps of env 0's episode (the recordings of equal length)."""
    env.reset(seed=seed)
    steps = env.plant.episode_steps(int(env.plant.ref[0]))
    zero_force = -np.ones((env.num_envs, env.single_action_space.shape[0]), np.float32)
    q, qd = [], []
    for _ in range(steps):
        p = env.privileged()
        q.append(p["q_ref"] + p["deviation"])
        qd.append(env.plant.qd_ref[env.plant.start + env.plant.k] + p["velocity"])
        env.step(zero_force)
    q, qd = np.stack(q, axis=1), np.stack(qd, axis=1)  # [N, T, 7]
    rate = segment_rate(q.reshape(-1, len(JOINTS)), qd.reshape(-1, len(JOINTS)), segment, sensor_frame=True)
    return np.arange(steps) * env.dt, rate.reshape(env.num_envs, steps, 3)
