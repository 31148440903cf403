#!/usr/bin/env python3
"""Steps per second of taxirl from Python, in CPU time and wall time.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_bench.py [--env-bench build/bench/env_bench]

- single: TaxiEnv.step in a Python loop (reset at every episode end), the way a Gymnasium
  program drives Taxi-v3; random actions drawn in numpy beforehand.
- vector: VectorEnv.step with num_envs 1, 16, 256, random actions drawn in numpy, in blocks
  of 1024 calls (one numpy call per block) and, with 256 environments, also one numpy call
  per step; copy=False (the engine's buffers) and copy=True (new arrays, Gymnasium's default).
- with --env-bench, the C++ simulator's own rate (bench/env_bench) in the same run.
CPU time (time.process_time) is the number to compare on a machine others load; each
figure is the best of --repeat runs (the least disturbed).
"""
import argparse
import json
import os
import subprocess
import time

import numpy as np

import taxirl

GYMNASIUM_TAXI_V3 = (120_000, 180_000)  # steps/s measured earlier on this machine


REPEAT = 3


def timed(run, steps):
    best = {"steps": steps, "cpu_steps_per_s": 0.0, "wall_steps_per_s": 0.0}
    for _ in range(REPEAT):
        wall, cpu = time.perf_counter(), time.process_time()
        run()
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        best["cpu_steps_per_s"] = max(best["cpu_steps_per_s"], steps / cpu)
        best["wall_steps_per_s"] = max(best["wall_steps_per_s"], steps / wall)
    return best


def single(game, steps):
    env = taxirl.make(game)
    actions = np.random.default_rng(0).integers(6, size=steps).tolist()
    env.reset(seed=0)

    def run():
        step, reset = env.step, env.reset
        for action in actions:
            _, _, terminated, truncated, _ = step(action)
            if terminated or truncated:
                reset()

    return timed(run, steps)


def vector(game, num_envs, steps, copy, draw_per_call):
    vec = taxirl.vector(game, num_envs, seed=0, copy=copy)
    vec.reset()
    calls = max(1, steps // num_envs)
    rng = np.random.default_rng(0)
    block = 1024

    def run_blocks():
        step = vec.step
        done = 0
        while done < calls:
            actions = rng.integers(6, size=(block, num_envs))
            for row in actions[: calls - done]:
                step(row)
            done += block

    def run_per_call():
        step, integers = vec.step, rng.integers
        for _ in range(calls):
            step(integers(6, size=num_envs))

    return timed(run_per_call if draw_per_call else run_blocks, calls * num_envs)


def env_bench(path):
    output = subprocess.run(
        [path, "--benchmark_filter=Simulator/(classic|three)$", "--benchmark_format=json",
         "--benchmark_min_time=0.5", f"--benchmark_repetitions={REPEAT}"],
        capture_output=True, text=True, check=True).stdout
    rates = {}
    for b in json.loads(output)["benchmarks"]:
        rates[b["run_name"]] = max(rates.get(b["run_name"], 0.0), b["items_per_second"])
    for name, rate in rates.items():
        print(f"C++ {name}: {rate / 1e6:.0f} M steps/s (CPU, best of {REPEAT})")


def main():
    global REPEAT
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env-bench", help="path of bench/env_bench, for the C++ rate")
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=REPEAT)
    args = parser.parse_args()
    REPEAT = args.repeat
    print(f"load average {os.getloadavg()}")
    if args.env_bench:
        env_bench(args.env_bench)
    for game in ("classic", "three"):
        r = single(game, args.steps)
        print(f"{game} single env.step: {r['cpu_steps_per_s'] / 1e3:.0f} k steps/s CPU, "
              f"{r['wall_steps_per_s'] / 1e3:.0f} k wall; "
              f"x Gymnasium Taxi-v3 {r['cpu_steps_per_s'] / GYMNASIUM_TAXI_V3[1]:.1f}-"
              f"{r['cpu_steps_per_s'] / GYMNASIUM_TAXI_V3[0]:.1f}")
        for num_envs in (1, 16, 256):
            for copy in (False, True):
                for per_call in (False, True) if num_envs == 256 else (False,):
                    steps = args.steps * (8 if num_envs == 256 else 1)
                    r = vector(game, num_envs, steps, copy, per_call)
                    print(f"{game} vector num_envs={num_envs:3d} copy={copy!s:5} "
                          f"actions={'per call' if per_call else 'blocks  '}: "
                          f"{r['cpu_steps_per_s'] / 1e6:7.2f} M steps/s CPU, "
                          f"{r['wall_steps_per_s'] / 1e6:7.2f} M wall")
    if args.env_bench:
        env_bench(args.env_bench)
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
