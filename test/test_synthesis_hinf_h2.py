"""H∞ and H2 syntheses: optimality, SLICOT cross-check, ill-posed plants in bounded time."""
import time

import control
import numpy as np
import pytest

from uarm_control.synthesis.bounded import (
    SynthesisTimeout,
    WorkerError,
    call_with_timeout,
)
from uarm_control.synthesis.generalized_plant import build_generalized_plant
from uarm_control.synthesis.h2 import h2_optimal_cost, h2_riccati, h2syn, zero_d11
from uarm_control.synthesis.hinf import (
    IllPosedPlantError,
    hinf_feasible,
    hinfsyn,
    normalize_plant,
)
from uarm_control.synthesis.lti import SS, is_stable, lft_lower
from uarm_control.synthesis.norms import NormError, h2_norm
from uarm_control.synthesis.weights import seed_phase_parameters


def _plant(phase, **kw):
    p = build_generalized_plant(seed_phase_parameters(phase, **kw))
    return SS(p.A, p.B, p.C, p.D), p.nu


def _slycot_gamma(A, B, C, D, n):
    K, CL, gam, rcond = control.hinfsyn(control.ss(A, B, C, D), n, n)
    return float(gam), float(control.system_norm(CL, "inf"))


@pytest.mark.parametrize("phase", [1, 2])
def test_hinf_gamma_matches_slycot_and_controller_meets_it(phase):
    P, n = _plant(phase)
    r = hinfsyn(P, n, n)
    g_sly, cl_sly = call_with_timeout(_slycot_gamma, P.A, P.B, P.C, P.D, n, timeout=60)
    # SB10AD's closed loop norm is achievable, so it cannot be below our infeasible bracket end
    assert r.gamma_lower <= cl_sly * (1 + 1e-9)
    assert r.gamma_opt == pytest.approx(g_sly, rel=2e-3)
    assert r.gamma_opt / r.gamma_lower <= 1 + 1.01e-4   # the stated bisection tolerance
    cl = lft_lower(P, r.K, n, n)
    assert is_stable(cl)
    achieved = control.system_norm(control.ss(cl.A, cl.B, cl.C, cl.D), "inf")
    assert achieved <= r.gamma * (1 + 1e-6)
    # nobody beats the optimum: below the bracket the level is infeasible
    N = normalize_plant(P, n, n)
    assert not hinf_feasible(N, 0.99 * r.gamma_opt)[0]
    assert achieved >= r.gamma_lower * (1 - 1e-9)


def _with(P, **changes):
    A, B, C, D = P.A.copy(), P.B.copy(), P.C.copy(), P.D.copy()
    for k, f in changes.items():
        f(locals()[k])
    return SS(A, B, C, D)


def test_ill_posed_plants_give_clear_errors():
    P, n = _plant(2)
    D = P.D.copy()
    D[0:2, 4:6] = 0.0                               # D12 = 0: singular problem
    with pytest.raises(IllPosedPlantError, match="D12 is not full column rank"):
        hinfsyn(SS(P.A, P.B, P.C, D), n, n)
    D = P.D.copy()
    D[4:6, 2:4] = 0.0                               # D21 = 0: no measurement noise
    with pytest.raises(IllPosedPlantError, match="D21 is not full row rank"):
        hinfsyn(SS(P.A, P.B, P.C, D), n, n)
    A = P.A.copy()
    A[6, 6] = A[7, 7] = 0.0                         # W_e with a pure integrator
    with pytest.raises(IllPosedPlantError, match="detectable|stabilisable|imaginary axis"):
        hinfsyn(SS(A, P.B, P.C, P.D), n, n)
    with pytest.raises(IllPosedPlantError):
        h2syn(SS(A, P.B, P.C, P.D), n, n)


def test_slycot_hinfsyn_on_singular_plant_is_stopped_in_bounded_time():
    P, n = _plant(2)
    D = P.D.copy()
    D[0:2, 4:6] = 0.0
    # SB10AD loops on this plant (it neither answers nor raises); the worker is killed after 3 s of
    # its CPU time. (An error the worker raises is WorkerError: test_worker_forwards_exceptions.)
    start = time.monotonic()
    with pytest.raises(SynthesisTimeout, match="did not finish within 3 s of CPU time"):
        call_with_timeout(_slycot_gamma, P.A, P.B, P.C, D, n, timeout=3.0)
    assert time.monotonic() - start < 120.0  # killed, not left running (wall: however busy the machine)


def test_the_bound_is_the_workers_cpu_time_so_a_slow_live_call_is_not_killed():
    """issue 19: a wall-clock limit fails a design that is only slow on a busy machine. A call that
    waits (no CPU) for longer than the limit returns; one that computes past it is stopped."""
    import time

    def wait_then_answer():
        time.sleep(1.5)
        return 7

    def spin():
        while True:
            pass
    assert call_with_timeout(wait_then_answer, timeout=0.5) == 7
    start = time.monotonic()
    with pytest.raises(SynthesisTimeout, match="CPU time"):
        call_with_timeout(spin, timeout=0.5)
    assert time.monotonic() - start < 30.0  # stopped, not left running


def test_worker_forwards_exceptions():
    def boom():
        raise ValueError("bad plant")
    with pytest.raises(WorkerError, match="bad plant"):
        call_with_timeout(boom, timeout=10)


@pytest.mark.parametrize("phase", [1, 2])
def test_h2_controller_is_optimal_and_d11_treatment(phase):
    P, n = _plant(phase)
    K = h2syn(P, n, n)
    assert np.allclose(K.D, 0.0)                     # strictly proper
    cl = lft_lower(P, K, n, n)
    assert is_stable(cl)
    # the true H2 norm is infinite (D11 != 0); h2syn silently ignores D11:
    with pytest.raises(NormError):
        h2_norm(cl, strictly_proper_part=False)
    K0 = h2syn(zero_d11(P, n, n), n, n)
    np.testing.assert_allclose(K.A, K0.A)
    # closed-form optimum tr(B1'X B1) + tr(R F Y F') and our own Riccati controller
    J = h2_norm(cl)
    assert J == pytest.approx(h2_optimal_cost(P, n, n), rel=1e-6)
    Kr = h2_riccati(P, n, n)[0]
    assert h2_norm(lft_lower(P, Kr, n, n)) == pytest.approx(J, rel=1e-6)
    # and SLICOT's H2 controller (SB10HD through control.h2syn) on the same plant, D11 zeroed
    P0 = zero_d11(P, n, n)
    K_sly = control.h2syn(control.ss(P0.A, P0.B, P0.C, P0.D), n, n)
    cl_sly = lft_lower(P, SS(K_sly.A, K_sly.B, K_sly.C, K_sly.D), n, n)
    assert h2_norm(cl_sly) == pytest.approx(J, rel=1e-6)
    # local optimality: random perturbations of the controller never decrease the cost
    rng = np.random.default_rng(phase)
    checked = 0
    for _ in range(5):
        dA, dB, dC = (1e-3 * rng.standard_normal(M.shape) * (1 + np.abs(M))
                      for M in (K.A, K.B, K.C))
        Kp = SS(K.A + dA, K.B + dB, K.C + dC, K.D)
        clp = lft_lower(P, Kp, n, n)
        if is_stable(clp):
            assert h2_norm(clp) >= J * (1 - 1e-9)
            checked += 1
    assert checked == 5  # perturbations of 0.1 % keep the loop stable: every one is compared


def _blocked_signals() -> set:
    import signal
    return set(signal.pthread_sigmask(signal.SIG_BLOCK, []))


def test_ctrl_c_cannot_fall_into_the_fork_of_a_bounded_call(monkeypatch):
    """A SIGINT arriving during the worker's fork raised its KeyboardInterrupt in an at-fork callback,
    where Python ignores it (``design`` then ran on, exit 0: 1 in 30 interrupts). So SIGINT is blocked
    exactly across the fork, unblocked after it in the parent and in the worker."""
    import multiprocessing.context
    import signal

    from uarm_control.synthesis.bounded import call_with_timeout
    seen = []
    start = multiprocessing.context.ForkProcess.start

    def watched(self):
        seen.append(signal.SIGINT in _blocked_signals())
        return start(self)

    monkeypatch.setattr(multiprocessing.context.ForkProcess, "start", watched)
    assert signal.SIGINT not in _blocked_signals()
    in_worker = call_with_timeout(_blocked_signals, timeout=30.0)
    assert seen == [True] and signal.SIGINT not in in_worker and signal.SIGINT not in _blocked_signals()
