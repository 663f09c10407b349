"""What a compiled controller core would cost per step: a probe for the choice of FMU layer.

The controller core is most of a co-simulation step (benchmarks/cosim_speed.py), and of it
the fuzzy basis (7)-(9), the filter (26) of Phi, the midpoint update of H and G (28) and the
finite-time law (31)-(32) with its Adams-Bashforth step and projection are most. This script
runs that per-step sequence twice on the same random measurements:

* with the project's numpy code (:class:`fmu_controller.fls.FuzzyBasis`,
  :class:`fmu_controller.adaptation.FiniteTimeEstimator`, the filter as the core does it);
* as one function compiled by numba, its state in four arrays (one call a step, as a
  compiled core inside the FMU would be called; B is symmetric, so its products are sums of
  rows, which the compiler vectorises without reordering any sum),

checks that the weights agree (relative 1e-12: the compiled loops sum in another order than
BLAS) and prints the cost per step of each, and what numba costs a process before the first
step (import and compilation, paid by every process that loads the FMU unless a cache
survives it). Not in the probe: the scalar signals (12)-(24), the PE monitor's eigvalsh
every 100 steps and the slave around the core. The probe is evidence for a decision, not a
second core: the project's controller stays the numpy one.

numba is not a dependency of the project: ``pip install numba`` first. Run:
``python benchmarks/compiled_core_probe.py [--steps 20000]``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from fmu_controller.adaptation import FiniteTimeEstimator
from fmu_controller.filters import lowpass_coefficients
from fmu_controller.fls import FuzzyBasis
from fmu_controller.parameters import ControllerParameters

# Rows of the vector state of the compiled step, and entries of its scalar state.
Z, PHI_F0, PHI_F1, W, PHI, INC0, INC1, O, HO, FACTORS = range(10)
(SCALE, DECAY, WEIGHT, V, V_BEFORE, R, H_GAMMA, L, O_EPS, W_MAX, STEP, A, B0, B1, X1, X2, X3,
 O_NORM) = range(18)


def compiled_step(njit):
    """The per-step sequence as one numba function ``step(M, vec, sc, centres)``."""

    @njit(cache=False)
    def step(M, vec, sc, centres):
        n = M.shape[0] - 1
        k = int(sc[STEP])
        # (7)-(9): one-dimensional factors shifted by the nearest centre, the lattice product
        # normalised once (the order of FuzzyBasis.evaluate); 3 inputs of m centres each.
        m = centres.shape[1] - 1  # the last column holds the gain
        total = 1.0
        for i in range(3):
            u = sc[X1 + i] * centres[i, m]  # the gain s_i / sigma is stored after the centres
            best, distance = 0, 1e300
            for j in range(m):
                d = abs(u - centres[i, j])
                if d < distance:
                    best, distance = j, d
            c_near = centres[i, best]
            total_i = 0.0
            for j in range(m):
                c = centres[i, j]
                g = math.exp((c - c_near) * ((2.0 * u - c_near) - c))
                vec[FACTORS, i * m + j] = g
                total_i += g
            total *= total_i
        inverse = 1.0 / total
        index = 0
        for a in range(m):
            for b in range(m):
                ab = vec[FACTORS, a] * vec[FACTORS, m + b]
                for c in range(m):
                    vec[PHI, index] = ab * (vec[FACTORS, 2 * m + c] * inverse)
                    index += 1
        # (26): Phi_f to t_k (rows PHI_F0/PHI_F1 take turns; the new one in row k % 2)
        new, old = (PHI_F0, PHI_F1) if k % 2 == 0 else (PHI_F1, PHI_F0)
        if k:
            for i in range(n):
                # a Phi_f + b1 Phi_{k-1} + b0 Phi_k; row Z holds Phi_{k-1} until (28) below
                vec[new, i] = sc[A] * vec[old, i] + sc[B1] * vec[Z, i] + sc[B0] * vec[PHI, i]
        # (28) by the midpoint rule, in the scaled representation H = scale B_H
        if k:
            scale = sc[SCALE] * sc[DECAY]
            if scale < 1e-20:
                for i in range(n + 1):
                    for j in range(n + 1):
                        M[i, j] *= scale
                scale = 1.0
            sc[SCALE] = scale
            half = 0.5 * math.sqrt(sc[WEIGHT] / scale)
            for i in range(n):
                vec[Z, i] = half * vec[PHI_F0, i] + half * vec[PHI_F1, i]
            vec[Z, n] = half * (sc[V] + sc[V_BEFORE])
            for i in range(n + 1):
                zi = vec[Z, i]
                for j in range(n + 1):
                    M[i, j] += zi * vec[Z, j]
        scale = sc[SCALE]
        # O_B = [B_H, B_G] [W_hat; -1], |O|, B_H O_B. B is symmetric, so a product is a sum
        # of rows, row j times W_j: independent sums per i, which the compiler vectorises.
        for i in range(n):
            vec[O, i] = -M[n, i]
            vec[HO, i] = 0.0
        for j in range(n):
            w = vec[W, j]
            for i in range(n):
                vec[O, i] += M[j, i] * w
        squares = 0.0
        for i in range(n):
            squares += vec[O, i] * vec[O, i]
        O_norm = scale * math.sqrt(squares)
        for j in range(n):
            o = vec[O, j]
            for i in range(n):
                vec[HO, i] += M[j, i] * o
        # (31)-(32): h Gamma (Phi r - L O - L H O / max(|O|, eps)), Adams-Bashforth, projection
        c_phi = sc[H_GAMMA] * sc[R]
        c_o = -sc[H_GAMMA] * sc[L] * scale
        c_ho = -sc[H_GAMMA] * sc[L] * scale * scale / max(O_norm, sc[O_EPS])
        this, other = (INC0, INC1) if k % 2 == 0 else (INC1, INC0)
        squares = 0.0
        for i in range(n):
            g = c_phi * vec[PHI, i] + c_o * vec[O, i] + c_ho * vec[HO, i]
            vec[this, i] = g
            vec[W, i] += g if k == 0 else 1.5 * g - 0.5 * vec[other, i]
            squares += vec[W, i] * vec[W, i]
        if squares > sc[W_MAX] * sc[W_MAX]:
            factor = sc[W_MAX] / math.sqrt(squares)
            for i in range(n):
                vec[W, i] *= factor
        for i in range(n):
            vec[Z, i] = vec[PHI, i]  # Phi_{k-1} of the next filter step
        sc[O_NORM] = O_norm
        sc[STEP] = k + 1

    return step


def numpy_steps(params, h, measurements, V, r):
    """The project's code over the measurements, Phi and Phi_f in four rows that take turns
    with the parity of k as in :class:`fmu_controller.core.AdaptiveSuspensionController`
    (no copies); returns W_hat, the time per step and the estimator."""
    basis = FuzzyBasis(params.fls_centres, params.fls_width, params.fls_input_scaling)
    estimator = FiniteTimeEstimator.from_parameters(params, h)
    filt = lowpass_coefficients(params.kappa, h, params.filter_hold)
    rows = np.zeros((4, params.n_rules))
    # per parity: (Phi_k, the filter's bound dot, its inputs, Phi_f before, Phi_f after)
    turns = ((rows[2], np.array([filt.a, filt.b1, filt.b0]).dot, rows[0:3], rows[0], rows[3]),
             (rows[1], np.array([filt.b0, filt.b1, filt.a]).dot, rows[1:4], rows[3], rows[0]))
    ends = rows[::3]  # Phi_f before and after the step, in either turn
    t0 = time.perf_counter()
    for k in range(len(measurements)):
        Phi, filter_dot, inputs, before, after = turns[k % 2]
        basis.evaluate(measurements[k], Phi)
        if k:
            filter_dot(inputs, after)
            estimator.accumulate_midpoint(ends, V[k], V[k - 1])
        else:
            np.copyto(after, before)
        estimator.update(Phi, r[k])
    return estimator.W_hat.copy(), (time.perf_counter() - t0) / len(measurements), estimator


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    try:
        import numba
    except ImportError:
        sys.exit("This probe needs numba, which the project does not depend on: pip install numba")
    t_import = time.perf_counter() - t0

    params, h = ControllerParameters(), 1e-3
    if not (len(params.fls_inputs) == 3 and len({len(c) for c in params.fls_centres}) == 1):
        sys.exit("The probe's compiled basis is written for 3 inputs with equal centre counts.")
    rng = np.random.default_rng(1)
    measurements = rng.normal(size=(args.steps, 3)) * np.array([0.02, 0.2, 2.0])
    targets, errors = rng.normal(size=args.steps), rng.normal(size=args.steps)  # V, r
    W_numpy, t_numpy, estimator = numpy_steps(params, h, measurements, targets, errors)

    n = params.n_rules
    centres = np.array([[c / params.fls_width for c in cs] + [s / params.fls_width]
                        for cs, s in zip(params.fls_centres, params.fls_input_scaling)])
    filt = lowpass_coefficients(params.kappa, h, params.filter_hold)

    def fresh():
        M, vec, sc = np.zeros((n + 1, n + 1)), np.zeros((10, n + 1)), np.zeros(18)
        sc[[SCALE, DECAY, WEIGHT, H_GAMMA, L, O_EPS, W_MAX, A, B0, B1]] = (
            1.0, estimator._decay, estimator._weight, estimator._h_Gamma, estimator.L,
            estimator.O_epsilon, estimator.W_max, filt.a, filt.b0, filt.b1)
        return M, vec, sc

    t0 = time.perf_counter()
    step = compiled_step(numba.njit)
    step(*fresh(), centres)  # compiles
    t_compile = time.perf_counter() - t0
    M, vec, sc = fresh()
    t0 = time.perf_counter()
    for k in range(args.steps):
        sc[X1], sc[X2], sc[X3] = measurements[k]
        sc[V], sc[V_BEFORE], sc[R] = targets[k], targets[k - 1] if k else 0.0, errors[k]
        step(M, vec, sc, centres)
    t_compiled = (time.perf_counter() - t0) / args.steps
    W_compiled = vec[W, :n]
    deviation = float(np.max(np.abs(W_compiled - W_numpy)) / np.max(np.abs(W_numpy)))
    print(f"{args.steps} steps of the FLS (64 rules), the Phi filter, the midpoint H/G update "
          f"and the ft law (AB2, projection), paper's parameters, h = 1 ms")
    print(f"  numpy (the project's code): {t_numpy * 1e6:6.2f} us/step")
    print(f"  numba, one call a step:     {t_compiled * 1e6:6.2f} us/step "
          f"({t_numpy / t_compiled:.1f}x less)")
    print(f"  numba before the first step: import {t_import:.2f} s, compile {t_compile:.2f} s "
          f"(numba {numba.__version__})")
    print(f"  max |W_hat difference| / max |W_hat| after the run: {deviation:.1e}")
    if not deviation < 1e-12:
        sys.exit("The compiled sequence does not agree with the project's code.")


if __name__ == "__main__":
    main()
