"""The sampler of :mod:`.model`: the posterior's equal-weight draws.

The parameters (:data:`~.prior.PARAMETERS`) are mapped to an unconstrained
space (logistic in each bounded range; of the logarithm for the scales), where
:func:`_smc` runs: sequential Monte Carlo with likelihood tempering (Del Moral,
Doucet and Jasra 2006; adaptive steps as Jasra et al. 2011). Its
:data:`POSTERIOR_DRAWS` particles start as draws of the prior and are carried
to the posterior through ``prior L^b``, ``b`` from 0 to 1, each step as large
as keeps half the particles' weight, then resampled and moved by random-walk
Metropolis with the particles' own covariance. A ceiling-against-curve ridge,
a hierarchy of rotor factors or two modes are followed from the prior down,
which one Laplace fit cannot (an importance sampler on one fit, the earlier
sampler, could report a large effective sample size on a posterior it had not
covered). Every likelihood evaluation is one vectorised call over the
particles: about a second on two cores for a campaign's flights. The output
names the sampler, its steps and the effective sample size (the particles that
moved in the last step: each is then a fresh draw after an accepted move).
"""

from __future__ import annotations

import math

import numpy as np

from .likelihood import _Likelihood, _Space

__all__ = ["POSTERIOR_DRAWS"]

#: Particles of the sequential Monte Carlo, and so draws of the stored (equal-weight)
#: posterior.
POSTERIOR_DRAWS = 2000
#: The share of the particles the tempering keeps as its effective sample size, the most
#: moves per step, and the share of particles allowed never to have moved in a step's moves.
SMC_ESS = 0.5
SMC_MOVES = 12
SMC_STUCK = 0.1


def _posterior(lik: _Likelihood, space: _Space, rng: np.random.Generator):
    """Equal-weight posterior draws ``(P, POSTERIOR_DRAWS)``, the effective sample size and
    the sampler used, in words (module docstring)."""
    d = len(space.free)

    def both_z(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The log-likelihood and the log-prior (with the Jacobian) at particles ``z``."""
        x, logj = space.to_x(np.asarray(z, float).reshape(d, -1))
        return lik(x), space.log_prior(x) + logj

    if d == 0:
        x, _ = space.to_x(np.zeros((0, POSTERIOR_DRAWS)))
        return x, float(POSTERIOR_DRAWS), "nothing to sample (every quantity fixed)"
    z0 = space.to_z(space.prior_draws(POSTERIOR_DRAWS, rng))
    zs, ess, steps = _smc(both_z, z0, rng)
    method = (
        f"sequential Monte Carlo: {POSTERIOR_DRAWS} particles tempered from the prior to the "
        f"posterior in {steps} steps"
    )
    x, _ = space.to_x(zs)
    return x, ess, method


def _smc(both_z, z: np.ndarray, rng):
    """Sequential Monte Carlo from the prior to the posterior by likelihood tempering.

    Particles ``z`` ``(d, N)`` drawn from the prior (in the unconstrained space;
    ``both_z(z)`` their log-likelihood and log-prior) are moved through
    ``pi_b(z) ~ prior(z) L(z)^b``, ``b`` from 0 to 1: each step takes the largest
    ``b`` that keeps the weights' effective sample size at half the particles
    (bisection; Jasra et al. 2011), resamples (systematic) and moves every particle by
    random-walk Metropolis on ``pi_b`` with the particles' covariance scaled by
    ``2.38 / sqrt(d)`` (adapted to the acceptance), as many times as it takes for the
    chance that a particle has not moved to fall below :data:`SMC_STUCK` (at most
    :data:`SMC_MOVES`; Del Moral, Doucet and Jasra 2006). A curved ridge or two modes
    are followed from the prior down, which one Laplace fit cannot. Returns the
    particles (equal weights), the effective sample size (particles that moved
    during the last step's moves, at most N) and the number of steps.
    """
    d, n = z.shape
    ll, lp = both_z(z)
    beta, steps, scale = 0.0, 0, 2.38 / math.sqrt(d)
    moved_share = 1.0
    while beta < 1.0:
        llf = np.where(np.isfinite(ll), ll, -1e300)

        def ess(db: float, llf=llf) -> float:
            w = _weights(db * llf)
            return 1.0 / float(np.sum(w**2))

        if ess(1.0 - beta) >= SMC_ESS * n:
            db = 1.0 - beta
        else:
            lo, hi = 0.0, 1.0 - beta
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if ess(mid) >= SMC_ESS * n else (lo, mid)
            db = max(lo, 1e-12)
        w = _weights(db * llf)
        beta = min(1.0, beta + db)
        idx = _systematic(w, rng)
        z, ll, lp = z[:, idx], ll[idx], lp[idx]
        cov = np.cov(z) + 1e-12 * np.eye(d)
        chol = np.linalg.cholesky(np.atleast_2d(cov))
        never = np.ones(n, bool)
        for _ in range(SMC_MOVES):
            prop = z + scale * (chol @ rng.standard_normal((d, n)))
            llp, lpp = both_z(prop)
            with np.errstate(invalid="ignore"):
                a = np.log(rng.uniform(size=n)) < (lpp + beta * llp) - (lp + beta * ll)
            a &= np.isfinite(lpp) & np.isfinite(llp)
            z[:, a], ll[a], lp[a] = prop[:, a], llp[a], lpp[a]
            never &= ~a
            rate = float(np.mean(a))
            scale *= math.exp(rate - 0.25)  # aim at a quarter accepted
            if np.mean(never) < SMC_STUCK:
                break
        moved_share = 1.0 - float(np.mean(never))
        steps += 1
    return z, moved_share * n, steps


def _systematic(w: np.ndarray, rng) -> np.ndarray:
    """Systematic resampling: indices with counts within one of ``N w``."""
    n = w.size
    c = np.cumsum(w)
    c[-1] = 1.0
    return np.searchsorted(c, (rng.uniform() + np.arange(n)) / n)


def _weights(lw: np.ndarray) -> np.ndarray:
    lw = np.where(np.isfinite(lw), lw, -np.inf)
    w = np.exp(lw - np.max(lw))
    return w / w.sum()
