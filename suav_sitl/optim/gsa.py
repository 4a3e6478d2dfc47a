"""Gravitational Search Algorithm (Rashedi, Nezamabadi-pour & Saryazdi 2009, Inf. Sci. 179).

Equation numbers are those of the GSA paper:

- masses from fitness, m_i = (fit_i - worst)/(best - worst), M_i = m_i / sum m_j (eqs. 15-16);
- G(t) = G0 exp(-alpha t / T) (eq. 28 of the experiments, with G0 = 100 and alpha = 20);
- the acceleration of agent i from the Kbest heaviest agents j != i,
  a_i = sum_j rand_j G M_j (x_j - x_i) / (R_ij + eps), with R_ij the Euclidean distance
  (eqs. 7-10 and 21), rand_j drawn per dimension;
- v_i <- rand_i v_i + a_i and x_i <- x_i + v_i (eqs. 11-12), rand_i drawn per dimension.

Kbest falls linearly from N at the start to one agent at the end (the text at eq. 21); the
authors' code stops at 2 % of N instead, which ``kbest_final=0.02`` gives.

Infinite fitness (an infeasible candidate) has zero mass, like the worst finite agent, so it
pulls on nobody. The best and worst in eq. 15 are taken over the finite fitness values.
Agents leaving the box are clipped to it (the authors' code re-draws them at random).

G is not scale-free: G0 = 100 suits boxes about a hundred wide, like the paper's benchmarks.
``space="unit"`` is the normalised reading: the agents move in the unit box [0, 1]^dim,
mapped affinely to the bounds for every evaluation, with G0 read per unit width (``G0=1``
there is G0 = 100 on a box 100 wide).

Why GSA as printed freezes on the planning problem, and the default reading
-------------------------------------------------------------------------
Eq. 15's masses are linear in the fitness. The planner's penalty puts colliding paths near
1e7 and feasible ones near 55, so every agent that does not collide weighs the same to
within about 1e-4: the masses carry no ranking among the paths that matter, and the Kbest pull
toward their plain centroid, which often collides. Meanwhile G(t) = 100 exp(-20 t/T) has
fallen by e^-2 after a tenth of the run; agents keep no memory, so once the velocities
decay (below 1e-3 of the box by a third of the run, traced on the default scenario), the
best-so-far stops at iteration 0-11. Scaling G to the box (``space="unit"``) does not change
either cause. The default therefore reads GSA as the scale-free, memory-keeping variants do:

- ``mass="rank"``: m_i falls linearly with the rank of fit_i, m = (N - 1 - rank)/(N - 1),
  then eq. 16, so masses do not depend on the fitness scale (rank-based fitness
  assignment, as in rank-based GSA variants);
- ``gbest=True``: the velocity of the gbest-guided GSA of Mirjalili & Lewis 2014,
  v <- rand v + c1' rand a + c2' rand (gbest - x), with c1' = 2 - 2 (t/T)^3 and
  c2' = 2 (t/T)^3: gravity leads early, the best point found so far late.

``mass="fitness", gbest=False`` (the variant label ``gsa:paper``) is Rashedi et al. as printed.

References
----------
.. [1] E. Rashedi, H. Nezamabadi-pour, S. Saryazdi, "GSA: a gravitational search algorithm",
   Information Sciences 179 (13) (2009) 2232-2248, :doi:`10.1016/j.ins.2009.03.004`. Eqs. 7-12,
   15-16, 21 and 28.
.. [2] S. Mirjalili, A. Lewis, "Adaptive gbest-guided gravitational search algorithm", Neural
   Computing and Applications 25 (2014) 1569-1584. The gbest term and its adaptive
   coefficients; the random factor per dimension on each term is our reading.
"""

from __future__ import annotations

import numba
import numpy as np

from suav_sitl.optim._common import Run, clip, initial_population

_EPS = np.finfo(float).eps


MASSES = ("rank", "fitness")


def rank_masses(f: np.ndarray) -> np.ndarray:
    """Normalised masses from the rank of each fitness, heaviest for the best: m_i = (N - 1 -
    rank_i)/(N - 1), M_i = m_i / sum m_j (eq. 16). Ties rank in index order; +inf and NaN
    rank last."""
    n = len(f)
    rank = np.empty(n)
    rank[np.argsort(np.where(np.isnan(f), np.inf, f), kind="stable")] = np.arange(n)
    m = (n - 1 - rank) / max(n - 1, 1)
    return m / m.sum() if m.sum() > 0 else np.full(n, 1.0 / n)


def masses(f: np.ndarray) -> np.ndarray:
    """Normalised masses M_i from fitness, heaviest for the best (eqs. 15-16).

    Agents with +inf fitness weigh nothing. If every fitness is equal, or none is finite, all
    agents weigh the same. If some fitness is -inf, those agents carry all the mass.
    """
    finite = np.isfinite(f)
    if np.any(f == -np.inf):
        m = (f == -np.inf).astype(float)
    elif not finite.any():
        m = np.ones_like(f)
    else:
        best, worst = f[finite].min(), f[finite].max()
        m = np.zeros_like(f)
        m[finite] = 1.0 if best == worst else (f[finite] - worst) / (best - worst)
    return m / m.sum()


def kbest(t: int, max_iter: int, n: int, final: float) -> int:
    """Number of agents that attract the others at update t (t = 0 first): N down to final N."""
    done = (t + 1) / max_iter
    return max(1, round(n * (final + (1.0 - done) * (1.0 - final))))


def accelerations(
    rng: np.random.Generator, X: np.ndarray, M: np.ndarray, order: np.ndarray, G: float
) -> np.ndarray:
    """a_i^d = sum over attracting j != i of rand_ij^d G M_j (x_j^d - x_i^d)/(R_ij + eps).

    ``order`` lists the attracting agents (the Kbest heaviest). rand is drawn for every pair
    and every dimension: eqs. 9-10 are written per dimension d, and the authors' code draws it
    so. (One draw per pair makes the swarm collapse early: 30-D sphere stalls near 3e2.)

    Those N Kbest dim draws dominate the cost of GSA, so they are taken at 16-bit resolution
    (each 64-bit output of the run's generator gives four) and summed by a compiled kernel.
    """
    shape = (len(X), len(order), X.shape[1])
    count = shape[0] * shape[1] * shape[2]
    bits = rng.bit_generator.random_raw((count + 3) // 4).view(np.uint16)[:count]
    return _pull(X, order, G * M[order], bits.reshape(shape))


@numba.njit(cache=True)
def _pull(X: np.ndarray, order: np.ndarray, GM: np.ndarray, bits: np.ndarray) -> np.ndarray:
    """sum_j (bits_ij^d / 2^16) GM_j (x_j^d - x_i^d) / (R_ij + eps) over j in order.

    Coincident agents (R = 0: j == i, or two agents clipped into the same corner) exert no
    force, as x_j - x_i = 0 for them.

    Compiled without ``fastmath``: with reassociation allowed, LLVM sums R_ij^2 in vector lanes
    only when a run-time check finds the arrays far enough apart in memory, so the last bits
    depended on where the heap put them, and equal seeds could give different runs.
    """
    n, dim = X.shape
    a = np.zeros((n, dim))
    diff = np.empty(dim)
    for i in range(n):
        for jj in range(order.size):
            j = order[jj]
            R2 = 0.0
            for d in range(dim):
                diff[d] = X[j, d] - X[i, d]
                R2 += diff[d] * diff[d]
            if R2 == 0.0 or GM[jj] == 0.0:
                continue
            w = GM[jj] / (np.sqrt(R2) + _EPS) / 65536.0
            for d in range(dim):
                a[i, d] += w * bits[i, jj, d] * diff[d]
    return a


def solve(
    run: Run,
    lo: np.ndarray,
    hi: np.ndarray,
    pop_size: int,
    max_iter: int,
    rng: np.random.Generator,
    *,
    G0: float = 100.0,
    alpha: float = 20.0,
    kbest_final: float | None = None,
    space: str = "bounds",
    mass: str = "rank",
    gbest: bool = True,
) -> None:
    """Minimise with GSA.

    Options
    -------
    G0, alpha : float
        Gravitational constant G(t) = G0 exp(-alpha t / T); 100 and 20 (Rashedi et al.).
    kbest_final : float or None
        Share of the agents that still attract at the last update. None (the paper): one
        agent. 0.02 reproduces the authors' code.
    space : {"bounds", "unit"}
        Where the agents move: in the bounds themselves (Rashedi et al.), or in the unit box
        mapped to the bounds (normalised GSA; give G0 per unit width, e.g. ``G0=1``).
    mass : {"rank", "fitness"}
        Masses from the fitness ranks (the default, scale-free) or linear in the fitness
        (eq. 15 as printed).
    gbest : bool
        Add the gbest-guided term of Mirjalili & Lewis 2014 (the default) or not (Rashedi
        et al.). See the module docstring for why the defaults differ from the paper.
    """
    if space not in ("bounds", "unit"):
        raise ValueError(f"unknown space {space!r}; use 'bounds' or 'unit'")
    if mass not in MASSES:
        raise ValueError(f"unknown mass {mass!r}; use 'rank' or 'fitness'")
    final = 1.0 / pop_size if kbest_final is None else float(kbest_final)
    weigh = rank_masses if mass == "rank" else masses
    if space == "unit":
        scale, lo_run, hi_run = hi - lo, lo, hi
        lo, hi = np.zeros_like(lo), np.ones_like(hi)
    X = initial_population(rng, lo, hi, pop_size)
    V = np.zeros_like(X)

    def evaluate(X: np.ndarray) -> np.ndarray:
        return run.evaluate(X if space == "bounds" else clip(lo_run + X * scale, lo_run, hi_run))

    f = evaluate(X)
    best_x, best_f = X[int(np.argmin(f))].copy(), float(np.min(f))
    for t in range(max_iter):
        G = G0 * np.exp(-alpha * (t + 1) / max_iter)
        order = np.argsort(f, kind="stable")[: kbest(t, max_iter, pop_size, final)]
        a = accelerations(rng, X, weigh(f), order, G)
        if gbest:
            share = ((t + 1) / max_iter) ** 3
            pull = 2.0 * share * rng.random(X.shape) * (best_x - X)
            a = (2.0 - 2.0 * share) * rng.random(X.shape) * a + pull
        V = rng.random(V.shape) * V + a
        X = clip(X + V, lo, hi)
        f = evaluate(X)
        if run.stopped:
            return
        if f.min() < best_f:
            best_x, best_f = X[int(np.argmin(f))].copy(), float(np.min(f))
