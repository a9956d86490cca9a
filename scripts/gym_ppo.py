"""A short PPO training on flexarm/PressTrack-v1 with Stable-Baselines3's
defaults, to show what a default learner makes of the task: the learning curve
of docs/gym.md ("What training takes").

    pip install './crates/flexarm-py[sb3]'
    nice -n 19 python scripts/gym_ppo.py [--steps 300000] [--eval-every 25000] [--seed 0]
        [--env flexarm/PressTrack-v1] [--kwargs '{"residual_scale": [2, 1]}']

PPO("MlpPolicy") with every hyperparameter at its default, on 4 sub-environments
of the native vector env through flexarm.gym.sb3 (seed --seed; torch on one
thread, CPU). Every --eval-every steps the deterministic policy plays the
same 16 evaluation episodes (seeds 1000 to 1015, never trained on); the table
gives their mean return, the share that lost the surface, the mean |tracking
error| and |force error| over each episode's last second, and the mean |action|,
beside the zero action (the base law alone) on the same episodes. Prints a
Markdown table (and JSON with --json). Not a test: minutes of CPU.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecMonitor

import flexarm.gym  # noqa: F401
from flexarm.gym.sb3 import make_sb3_vec_env

EVAL_SEEDS = range(1000, 1016)


def evaluate(env_id: str, policy, kwargs: dict) -> dict[str, float]:
    env = gym.make(env_id, **kwargs)
    returns, lost, track, force, act = [], 0, [], [], []
    for seed in EVAL_SEEDS:
        obs, _ = env.reset(seed=seed)
        total, e, f = 0.0, [], []
        while True:
            a = policy(obs)
            obs, r, term, trunc, info = env.step(a)
            total += r
            act.append(np.abs(a).mean())
            e.append(abs(info["tracking_error"]))
            f.append(abs(info["normal_force"] - env.unwrapped.targets.force_desired))
            if term or trunc:
                lost += int(term)
                break
        returns.append(total)
        track.append(np.mean(e[-100:]))
        force.append(np.mean(f[-100:]))
    return {
        "return": float(np.mean(returns)),
        "lost": lost / len(EVAL_SEEDS),
        "tracking_mm": 1e3 * float(np.mean(track)),
        "force_n": float(np.mean(force)),
        "mean_abs_action": float(np.mean(act)),
    }


class Curve(BaseCallback):
    def __init__(self, env_id: str, every: int, kwargs: dict) -> None:
        super().__init__()
        self.env_id, self.every, self.next, self.rows, self.t0 = env_id, every, every, [], time.time()
        self.kwargs = kwargs

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next:
            self.next += self.every
            row = evaluate(self.env_id, lambda o: self.model.predict(o, deterministic=True)[0], self.kwargs)
            row.update(steps=self.num_timesteps, wall_s=time.time() - self.t0)
            self.rows.append(row)
            print(json.dumps(row), flush=True)
        return True


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=300_000)
    p.add_argument("--eval-every", type=int, default=25_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--env", default="flexarm/PressTrack-v1")
    p.add_argument("--kwargs", default="{}", help='the environment\'s kwargs as JSON, e.g. \'{"residual_scale": [2, 1]}\'')
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    kwargs = json.loads(a.kwargs)
    torch.set_num_threads(1)
    zero = evaluate(a.env, lambda o: np.zeros(2, np.float32), kwargs)
    print(json.dumps({"zero_action": zero}), flush=True)
    venv = VecMonitor(make_sb3_vec_env(a.env, n_envs=4, seed=a.seed, **kwargs))
    model = PPO("MlpPolicy", venv, seed=a.seed, device="cpu", verbose=0)
    curve = Curve(a.env, a.eval_every, kwargs)
    model.learn(total_timesteps=a.steps, callback=curve)
    if a.json:
        print(json.dumps({"zero_action": zero, "curve": curve.rows}))
    print(f"\n{a.env} {kwargs}, PPO defaults, 4 envs, seed {a.seed}; evaluation: 16 episodes (seeds 1000-1015), deterministic policy\n")
    print("| steps | mean return | lost the surface | tracking error (last 1 s) | force error (last 1 s) | mean abs(action) | wall |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    print(f"| zero action | {zero['return']:.1f} | {zero['lost']:.0%} | {zero['tracking_mm']:.2f} mm | {zero['force_n']:.3f} N | 0 | - |")
    for r in curve.rows:
        print(
            f"| {r['steps']:,} | {r['return']:.1f} | {r['lost']:.0%} | {r['tracking_mm']:.2f} mm | {r['force_n']:.3f} N "
            f"| {r['mean_abs_action']:.2f} | {r['wall_s']:.0f} s |"
        )


if __name__ == "__main__":
    main()
