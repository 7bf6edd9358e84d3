"""The sampler of :mod:`.model`: the posterior's equal-weight draws.

The parameters (:data:`~.prior.PARAMETERS`) are mapped to an unconstrained
space (logistic in each bounded range; of the logarithm for the scales). The
mode is found with ``scipy.optimize.minimize`` (BFGS from the best of a few
prior draws) and its Laplace covariance with ``scipy.differentiate.hessian``.
Then, in the usual case (pushes at more than one load, every quantity
told), importance sampling from a defensive mixture (80 % a multivariate t
with 4 degrees of freedom on the Laplace fit, refitted to the weighted draws
while the effective sample size is short; 20 % the prior, which keeps the
weights bounded: Hesterberg 1995; ``scipy.stats``) reaches an effective
sample size of 1000 in well under a second. Where it does not (the early
flights, whose posterior is a curved ridge of ceiling against curve that no
ellipse covers), ``emcee``'s ensemble sampler (differential-evolution moves,
64 walkers started from the importance draws) runs until the chain's
effective sample size is 1000 and it is 20 autocorrelation times long (4000
steps at most): a few seconds. The draws are reduced to 4000 equal-weight
draws, the stored posterior; the output names the sampler and the
effective sample size.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize, stats

from .likelihood import _Likelihood, _Space
from .prior import PARAMETERS

__all__ = ["POSTERIOR_DRAWS", "TARGET_ESS"]

#: Draws of the stored (equal-weight) posterior.
POSTERIOR_DRAWS = 4000
#: Effective sample size the sampler aims at.
TARGET_ESS = 1000
#: Importance sampling: first round's draws and the defensive (prior) share of the mixture.
IS_DRAWS = 8000
DEFENSIVE = 0.2
T_DOF = 4.0
#: The ensemble sampler (where importance sampling falls short): walkers, burn-in, steps
#: per round and the longest chain.
WALKERS = 64
BURN_STEPS = 300
CHAIN_STEPS = 500
MAX_STEPS = 4000


def _posterior(lik: _Likelihood, space: _Space, rng: np.random.Generator):
    """Equal-weight posterior draws ``(7, POSTERIOR_DRAWS)``, the effective sample size and
    the sampler used, in words."""
    d = len(space.free)

    def logpost_z(z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, float)
        shape = z.shape[1:]
        zz = z.reshape(d, -1)
        x, logj = space.to_x(zz)
        lp = space.log_prior(x) + logj
        ok = np.isfinite(lp)
        out = np.full(lp.shape, -np.inf)
        if np.any(ok):
            out[ok] = lp[ok] + lik(x[:, ok])
        return out.reshape(shape)

    if d == 0:
        x, _ = space.to_x(np.zeros((0, POSTERIOR_DRAWS)))
        return x, float(POSTERIOR_DRAWS), "nothing to sample (every quantity fixed)"
    # the mode: BFGS from the prior mean and the best of a few prior draws
    starts = space.to_z(space.prior_draws(64, rng))
    mean_x = np.array([[space.prior.term(n).mean()] for n in PARAMETERS])
    starts = np.hstack([space.to_z(mean_x), starts])
    vals = logpost_z(starts)

    def grad(z):
        # central differences, every point in one vectorised evaluation
        h = 1e-5 * np.maximum(1.0, np.abs(z))
        pts = np.hstack([z[:, None] + np.diag(h), z[:, None] - np.diag(h)])
        v = logpost_z(pts)
        g = (v[:d] - v[d:]) / (2 * h)
        return -np.where(np.isfinite(g), g, 0.0)

    best = None
    for j in np.argsort(-vals)[:2]:
        res = optimize.minimize(
            lambda z: -float(logpost_z(z[:, None])[0]), starts[:, j], jac=grad, method="BFGS"
        )
        if best is None or res.fun < best.fun:
            best = res
    z0 = best.x
    cov = _laplace_cov(logpost_z, z0)
    zs, w, ess = _importance(logpost_z, space, z0, cov, rng)
    method = "importance sampling from the Laplace fit"
    if ess < TARGET_ESS:
        zs, ess = _mcmc(logpost_z, zs[:, rng.choice(zs.shape[1], size=4 * WALKERS, p=w)], rng)
        w = np.full(zs.shape[1], 1.0 / zs.shape[1])
        method = "MCMC (emcee's ensemble sampler; the Laplace fit did not cover the posterior)"
    if np.all(w == w[0]):
        pick = np.linspace(0, zs.shape[1] - 1, POSTERIOR_DRAWS).round().astype(int)
    else:
        pick = rng.choice(zs.shape[1], size=POSTERIOR_DRAWS, p=w)
    x, _ = space.to_x(zs[:, pick])
    return x, ess, method


def _importance(logpost_z, space: _Space, z0, cov, rng):
    """Adaptive defensive importance sampling: draws ``(d, N)``, weights and the ESS."""
    d = z0.size
    loc = z0
    zs, lw, ess = np.zeros((d, 0)), np.zeros(0), 0.0
    # a t on the Laplace fit, refitted to the weighted draws (moment matching) while the
    # effective sample size is short; 20 % prior draws keep the weights bounded
    for rnd in range(3):
        prop = stats.multivariate_t(loc=loc, shape=cov, df=T_DOF)
        n = IS_DRAWS * 2**rnd
        k_prior = int(round(DEFENSIVE * n))
        zp = space.to_z(space.prior_draws(k_prior, rng))
        zt = np.atleast_2d(prop.rvs(size=n - k_prior, random_state=rng)).reshape(n - k_prior, d).T
        z = np.hstack([zp, zt])
        xz, logj = space.to_x(z)
        lprior_z = space.log_prior(xz) + logj
        lq = np.logaddexp(
            math.log(DEFENSIVE) + lprior_z, math.log(1 - DEFENSIVE) + prop.logpdf(z.T)
        )
        lw_new = logpost_z(z) - lq
        w_new = _weights(lw_new)
        ess_new = 1.0 / float(np.sum(w_new**2))
        if rnd and ess_new <= ess:
            break
        zs, lw, ess = z, lw_new, ess_new
        if ess >= TARGET_ESS:
            break
        w = _weights(lw)
        loc = np.sum(w * zs, axis=1)
        dz = zs - loc[:, None]
        cov = (w * dz) @ dz.T + 1e-9 * np.eye(d)
    return zs, _weights(lw), ess


def _mcmc(logpost_z, start: np.ndarray, rng):
    """emcee's ensemble sampler (differential-evolution moves) from ``start`` ``(d, >= W)``.

    Runs until the effective sample size reaches :data:`TARGET_ESS` and the chain
    is 20 autocorrelation times long, or :data:`MAX_STEPS`; returns the chain ``(d, N)``
    and its effective sample size.
    """
    import emcee

    d = start.shape[0]
    nw = max(WALKERS, 4 * d)
    p0 = start.T[:nw]
    if p0.shape[0] < nw:  # pragma: no cover - start has 4 W rows
        p0 = np.vstack([p0, p0[: nw - p0.shape[0]] + 1e-6])
    # resampled starts repeat: jitter them apart (the ensemble needs distinct walkers)
    p0 = p0 + 1e-4 * rng.standard_normal(p0.shape)
    sampler = emcee.EnsembleSampler(
        nw,
        d,
        lambda z: logpost_z(z.T),
        vectorize=True,
        moves=[(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)],
    )
    seed = int(rng.integers(2**31))
    state = emcee.State(p0, random_state=np.random.RandomState(seed).get_state())
    state = sampler.run_mcmc(state, BURN_STEPS)
    sampler.reset()
    steps = 0
    while True:
        state = sampler.run_mcmc(state, CHAIN_STEPS)
        steps += CHAIN_STEPS
        tau = float(np.max(sampler.get_autocorr_time(tol=0)))
        ess = steps * nw / max(tau, 1.0)
        if (ess >= TARGET_ESS and steps >= 20 * tau) or steps >= MAX_STEPS:
            break
    return sampler.get_chain(flat=True).T, ess


def _weights(lw: np.ndarray) -> np.ndarray:
    lw = np.where(np.isfinite(lw), lw, -np.inf)
    w = np.exp(lw - np.max(lw))
    return w / w.sum()


def _laplace_cov(logpost_z, z0: np.ndarray) -> np.ndarray:
    """``-H^-1`` at the mode, regularised to a positive-definite matrix of sane size."""
    from scipy.differentiate import hessian

    d = z0.size
    try:
        res = hessian(logpost_z, z0, initial_step=0.05, order=4, maxiter=4)
        h = np.asarray(res.ddf, float)
        good = np.all(np.isfinite(h))
    except (ValueError, FloatingPointError):  # pragma: no cover - defensive
        good = False
    if not good:
        h = -np.eye(d)
    h = 0.5 * (h + h.T)
    evals, evecs = np.linalg.eigh(-h)
    # curvature at least that of a z-space sd of 3 (wider than any logistic prior), at most 1e12
    evals = np.clip(evals, 1.0 / 9.0, 1e12)
    return (evecs / evals) @ evecs.T
