"""A fixed, seeded rollout of flexarm/PressTrack with random actions, saved to
(or compared with) an .npz file: the check that a refactoring of the
environment's engine leaves its numbers unchanged to the bit.

    python scripts/gym_rollout.py record OUT.npz [--env flexarm/PressTrack-v0]
    python scripts/gym_rollout.py compare OUT.npz [--env flexarm/PressTrack-v0]

It runs, for each action mode (residual, torque): the single environment
(`gym.make`, N = 1) over 1200 steps (several episodes, terminations and
truncations included, reset with seed 0 then unseeded), and the native vector
environment (N = 16, `vectorization_mode="vector_entry_point"`) over 400 steps
(next-step autoresets included), with actions drawn uniformly in [-1, 1] (and, in residual mode, in
[-0.2, 0.2] and [-0.02, 0.02] too: whole episodes that end by truncation) from a NumPy generator
of seed 1. Every observation, reward, flag and info value
(the error messages included) is stored; `compare` asserts equality of the
bytes.
"""

from __future__ import annotations

import argparse
import sys

import gymnasium as gym
import numpy as np

import flexarm.gym  # noqa: F401  (registers the environments)


def single(env_id: str, mode: str, amp: float, steps: int) -> dict[str, np.ndarray]:
    env = gym.make(env_id, action_mode=mode)
    rng = np.random.default_rng(1)
    obs, info = env.reset(seed=0)
    rows: dict[str, list] = {"obs": [obs], "reward": [], "terminated": [], "truncated": []}
    infos: dict[str, list] = {}
    for _ in range(steps):
        a = rng.uniform(-amp, amp, 2).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        rows["obs"].append(obs)
        rows["reward"].append(r)
        rows["terminated"].append(term)
        rows["truncated"].append(trunc)
        for k, v in info.items():
            infos.setdefault(k, []).append(str(v) if k == "error" else v)
        if term or trunc:
            obs, info = env.reset()
            rows["obs"].append(obs)
            for k, v in info.items():
                rows.setdefault(f"reset_{k}", []).append(v)
    out = {k: np.asarray(v) for k, v in rows.items()}
    out.update({f"info_{k}": np.asarray(v) for k, v in infos.items()})
    return out


def vector(env_id: str, mode: str, amp: float, n: int, steps: int) -> dict[str, np.ndarray]:
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", action_mode=mode)
    rng = np.random.default_rng(1)
    obs, info = envs.reset(seed=0)
    rows: dict[str, list] = {"obs": [obs], "reward": [], "terminated": [], "truncated": []}
    for k, v in info.items():
        rows.setdefault(f"info0_{k}", []).append(v)
    infos: dict[str, list] = {}
    for t in range(steps):
        a = rng.uniform(-amp, amp, (n, 2)).astype(np.float32)
        obs, r, term, trunc, info = envs.step(a)
        rows["obs"].append(obs)
        rows["reward"].append(r)
        rows["terminated"].append(term)
        rows["truncated"].append(trunc)
        for k, v in info.items():
            if k == "error":
                v = np.array([str(x) for x in v])
            infos.setdefault(k, []).append((t, v))
    out = {k: np.asarray(v) for k, v in rows.items()}
    for k, vs in infos.items():
        out[f"info_{k}_steps"] = np.asarray([t for t, _ in vs])
        out[f"info_{k}"] = np.asarray([v for _, v in vs])
    return out


def rollouts(env_id: str) -> dict[str, np.ndarray]:
    data: dict[str, np.ndarray] = {}
    for mode, amp in (("residual", 1.0), ("residual", 0.2), ("residual", 0.02), ("torque", 1.0)):
        for k, v in single(env_id, mode, amp, 1200).items():
            data[f"{mode}{amp}/n1/{k}"] = v
        for k, v in vector(env_id, mode, amp, 16, 400).items():
            data[f"{mode}{amp}/n16/{k}"] = v
    return data


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("command", choices=["record", "compare"])
    p.add_argument("file")
    p.add_argument("--env", default="flexarm/PressTrack-v0")
    a = p.parse_args()
    data = rollouts(a.env)
    if a.command == "record":
        np.savez(a.file, **data)
        ends = {k: int(v.sum()) for k, v in data.items() if k.endswith("terminated") or k.endswith("truncated")}
        print(f"recorded {len(data)} arrays to {a.file}; episode ends: {ends}")
        return 0
    ref = np.load(a.file)
    bad = sorted(set(ref.files) ^ set(data))
    for k in sorted(set(ref.files) & set(data)):
        x, y = ref[k], data[k]
        if x.dtype != y.dtype or x.shape != y.shape or x.tobytes() != y.tobytes():
            bad.append(k)
    n = sum(ref[k].size for k in ref.files)
    if bad:
        print(f"DIFFERENT: {len(bad)} of {len(ref.files)} arrays: {bad[:20]}")
        return 1
    print(f"identical to the bit: {len(ref.files)} arrays, {n} values")
    return 0


if __name__ == "__main__":
    sys.exit(main())
