"""Search the open-loop baselines of the muscle tasks on training seeds (public API only).

    python -m agents.gait_search msenv/Walker-v0     # a periodic gait: frequency and phases
    python -m agents.gait_search msenv/Jumper-v0     # a contract-then-extend pulse

A periodic gait (every muscle sin(2 pi f t + phase_i), `agents.heuristics.PeriodicGait`) is
searched in two stages: random phases at each frequency of a grid, then rounds of random
perturbations of the best so far (a (1 + lambda) evolution strategy), every candidate scored
by its mean return over the training seeds. A pulse (`JumpPulse`) is searched on a grid of
crouch and extend times. The result is printed as the entry of `agents.heuristics.GAITS`.
Training seeds are 0 to 7; the results tables score on seeds 10000 onwards.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from agents.heuristics import JumpPulse, PeriodicGait
from agents.rollout import first_episodes

TRAINING_SEEDS = range(8)
FREQUENCIES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0)
"""Hz: the grid of the gait's first stage"""


def _scores(policy, candidates: int, seeds, env_id: str, **kwargs) -> np.ndarray:
    """(candidates,) mean first-episode return of each candidate over `seeds`; the policy
    maps (candidates * len(seeds), D) observations, candidate-major, to actions."""
    seeds = list(seeds)
    returns, _, _ = first_episodes(policy, seeds * candidates, env_id, **kwargs)
    return returns.reshape(candidates, len(seeds)).mean(axis=1)


def _gait_scores(frequency, phases, seeds, env_id, **kwargs) -> np.ndarray:
    repeat = len(list(seeds))
    gait = PeriodicGait(np.repeat(frequency, repeat), np.repeat(phases, repeat, axis=0))
    return _scores(gait, len(phases), seeds, env_id, **kwargs)


def search_gait(env_id: str, seeds=TRAINING_SEEDS, frequencies=FREQUENCIES,
                per_frequency: int = 48, rounds: int = 6, per_round: int = 48,
                sigma: float = 0.6, seed: int = 0, **kwargs) -> dict:
    """The best periodic gait found: dict(frequency, phases, training_return)."""
    import gymnasium as gym

    rng = np.random.default_rng(seed)
    probe = gym.make(env_id, **kwargs)
    muscles = probe.action_space.shape[0]
    probe.close()
    frequency = np.repeat(np.asarray(frequencies, dtype=float), per_frequency)
    phases = rng.uniform(0.0, 2 * np.pi, (frequency.size, muscles))
    scores = _gait_scores(frequency, phases, seeds, env_id, **kwargs)
    best = int(np.argmax(scores))
    best_f, best_phases, best_score = frequency[best], phases[best], scores[best]
    for _ in range(rounds):
        f = best_f * np.exp(rng.normal(0.0, 0.1, per_round))
        p = best_phases + rng.normal(0.0, sigma, (per_round, muscles))
        scores = _gait_scores(f, p, seeds, env_id, **kwargs)
        k = int(np.argmax(scores))
        if scores[k] > best_score:
            best_f, best_phases, best_score = f[k], p[k], scores[k]
    return dict(frequency=round(float(best_f), 4),
                phases=[round(float(x), 4) for x in np.mod(best_phases, 2 * np.pi)],
                training_return=round(float(best_score), 4))


def search_pulse(env_id: str = "msenv/Jumper-v0", seeds=TRAINING_SEEDS, **kwargs) -> dict:
    """The best contract-then-extend pulse on a grid: dict(crouch, extend, training_return)."""
    import gymnasium as gym

    probe = gym.make(env_id, **kwargs)
    muscles = probe.action_space.shape[0]
    probe.close()
    crouch, extend = np.meshgrid(np.arange(0.02, 1.01, 0.04), np.arange(0.04, 1.21, 0.08))
    crouch, extend = crouch.ravel(), extend.ravel()
    repeat = len(list(seeds))
    pulse = JumpPulse(np.repeat(crouch, repeat), np.repeat(extend, repeat), muscles)
    scores = _scores(pulse, crouch.size, seeds, env_id, **kwargs)
    best = int(np.argmax(scores))
    return dict(crouch=round(float(crouch[best]), 4), extend=round(float(extend[best]), 4),
                training_return=round(float(scores[best]), 4))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("env_id")
    parser.add_argument("--seed", type=int, default=0, help="the search's own random seed")
    parser.add_argument("--per-frequency", type=int, default=48,
                        help="random phase vectors tried at each frequency")
    parser.add_argument("--rounds", type=int, default=6, help="rounds of perturbing the best")
    parser.add_argument("--per-round", type=int, default=48, help="perturbations per round")
    args = parser.parse_args(argv)
    gait = search_gait(args.env_id, seed=args.seed, per_frequency=args.per_frequency,
                       rounds=args.rounds, per_round=args.per_round)
    result = {"gait": gait}
    if args.env_id == "msenv/Jumper-v0":
        result["pulse"] = search_pulse()
    print(json.dumps({args.env_id: result}, indent=2))


if __name__ == "__main__":
    main()
