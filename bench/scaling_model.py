#!/usr/bin/env python3
"""The scaling model of the service, from the benchmarks' own JSON.

  scaling_model.py --capacity load.json [--real scaling.json] [--out model.json]
                   [--svg bench/scaling.svg]

Inputs (all CPU times, so that the other engineers' compiles on the shared cores distort
them least):
  c  the worker's rule alone, one 20-step rollout + gradient      (learner_load "worker")
  o  the worker's per-push codec and transport work: encoding the gradient, plus what the
     load client spends per push against the learner with 1 client (serialize, parse the
     Ack with its weights, ZeroMQ)
  S  the learner's serial service demand per push: CPU per push of its busiest thread at
     the client count where it applied the most pushes (the main loop; ZeroMQ's I/O thread
     runs beside it on another core)
  L  the transport's round-trip floor: the bare server's fastest round trip with 1 client
     (the minimum, as the load of the shared machine inflates the mean)
A worker's cycle is a closed loop: think time Z (its own work, on a core of its own), then
a visit to the learner (one server, demand S). Exact mean-value analysis of that closed
network (Lazowska et al., "Quantitative System Performance", ch. 6) gives the pushes per
second X(N) of N workers; speed-up(N) = X(N) / X(1); steps/s = X * steps per push.
  today      the worker waits for its Ack:       Z = R c + o + L
  pipelined  the next rollout is computed while the push is in flight:
             Z = max(R c + o, L) (the wire hides behind the compute when shorter); the
             learner's visit is still added to the cycle, so the model is conservative: a
             truly overlapped cycle is max(R c + o, L + S + queueing)
with R rollouts per push (today 1). The learner saturates at N* = (Z + S) / S workers,
where N / (Z + S) meets 1 / S. On this 2-core machine ("here") the CPU bounds it too:
X <= cores / (R c + o + S_all), S_all the learner's CPU per push over all its threads.
"""

import argparse
import json
import os
import subprocess
import sys

WORKER_COUNTS = [1, 2, 4, 8, 16, 32, 64]


def mva(n_max, service, think):
    """Exact MVA, one queueing centre (demand `service`) and a delay centre (`think`):
    the throughput for 1..n_max customers."""
    queue, out = 0.0, []
    for n in range(1, n_max + 1):
        response = service * (1 + queue)
        throughput = n / (think + response)
        queue = throughput * response
        out.append(throughput)
    return out


def inputs_from(capacity):
    worker = capacity["worker"]
    points = capacity["points"]
    k1 = points[0]["samples"][0]
    best = max(points, key=lambda p: p["learner_applied_per_second"])
    best_sample = max(best["samples"], key=lambda s: s["learner"]["applied_per_second"])
    bare1 = k1["bare"]
    wire = bare1["min_round_trip_us"]
    return {
        "c_us": worker["rule_cpu_us_per_push"],
        "o_us": worker["encode_cpu_us_per_push"] + k1["learner"]["client_cpu_us_per_push"],
        "S_us": best_sample["learner"]["server_busiest_thread_cpu_us_per_push"],
        "S_all_us": best_sample["learner"]["server_cpu_us_per_push"],
        "L_us": wire,
        "steps_per_rollout": worker["env_steps_per_push"],  # one rollout, timed alone
        "recorded_rollouts_per_push": round(capacity["model"]["env_steps_per_push"]
                                            / worker["env_steps_per_push"]),
        "saturating_clients": best["clients"],
        "learner_capacity_pushes_per_second": best["learner_applied_per_second"],
    }


def curve(p, rollouts, pipelined):
    compute = rollouts * p["c_us"] + p["o_us"]
    think = max(compute, p["L_us"]) if pipelined else compute + p["L_us"]
    x = mva(max(WORKER_COUNTS), p["S_us"] * 1e-6, think * 1e-6)
    steps = rollouts * p["steps_per_rollout"]
    return {
        "rollouts_per_push": rollouts, "pipelined": pipelined, "think_us": round(think, 2),
        "saturation_workers": round((think + p["S_us"]) / p["S_us"], 2),
        "points": [{"workers": n, "pushes_per_second": round(x[n - 1], 1),
                    "steps_per_second": round(x[n - 1] * steps),
                    "speedup": round(x[n - 1] / x[0], 3)} for n in WORKER_COUNTS],
    }


def speedup_at(c, workers):
    return next(q["speedup"] for q in c["points"] if q["workers"] == workers)


def here_prediction(p, workers, cores, rollouts, pipelined):
    """Steps/s of N workers with the chosen defaults on this machine: the MVA throughput,
    capped by the CPU."""
    compute = rollouts * p["c_us"] + p["o_us"]
    think = max(compute, p["L_us"]) if pipelined else compute + p["L_us"]
    x = mva(workers, p["S_us"] * 1e-6, think * 1e-6)[-1]
    cpu_cap = cores / ((compute + p["S_all_us"]) * 1e-6)
    return min(x, cpu_cap) * rollouts * p["steps_per_rollout"]


def draw(svg, model, real):
    today = model["curves"][0]
    lines = ["# workers today pipelined_R1 pipelined_Rmin ideal"]
    named = {c["name"]: c for c in model["curves"]}
    chosen = named.get(model["rollouts_needed_name"], model["curves"][-1])
    for i, n in enumerate(WORKER_COUNTS):
        lines.append(f"{n} {today['points'][i]['speedup']} "
                     f"{named['pipelined, R=1']['points'][i]['speedup']} "
                     f"{chosen['points'][i]['speedup']} {n}")
    data = svg + ".dat"
    with open(data, "w") as f:
        f.write("\n".join(lines) + "\n\n\n# workers measured_speedup model_here_speedup\n")
        for row in model.get("check_here", []):
            f.write(f"{row['workers']} {row['measured_speedup']} {row['model_speedup']}\n")
    terminal = ("pngcairo size 760,480 font 'sans,10'" if svg.endswith(".png") else
                "svg size 760,480 dynamic font 'sans,12' background '#ffffff'")
    script = f"""
set terminal {terminal}
set output '{svg}'
set title 'taxirl A3C: speed-up against workers (scaling model)'
set xlabel 'workers (each on a core of its own; the learner on its own)'
set ylabel 'env steps/s relative to 1 worker'
set logscale x 2
set logscale y 2
set xrange [0.9:70]
set yrange [0.5:70]
set key top left
set grid
plot '{data}' index 0 using 1:5 with lines dt 2 lc rgb '#999999' title 'ideal', \\
     12 with lines dt 3 lc rgb '#9467bd' title 'target: 12x at 16 workers', \\
     '' index 0 using 1:2 with linespoints lw 2 lc rgb '#d62728' title 'model, today (Ack awaited, 1 rollout/push)', \\
     '' index 0 using 1:3 with linespoints lw 2 lc rgb '#1f77b4' title 'model, pipelined, 1 rollout/push', \\
     '' index 0 using 1:4 with linespoints lw 2 lc rgb '#2ca02c' title 'model, {chosen["name"]}', \\
     '' index 1 using 1:2 with points pt 7 ps 1.4 lc rgb '#000000' title 'measured here (2 cores)', \\
     '' index 1 using 1:3 with points pt 6 ps 1.4 lc rgb '#ff7f0e' title 'model here (2 cores)'
"""
    subprocess.run(["gnuplot"], input=script, text=True, check=True)
    os.remove(data)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--capacity", required=True, help="learner_load's JSON")
    parser.add_argument("--real", help="service_bench.py scaling's JSON")
    parser.add_argument("--cores", type=float, default=2, help="cores of the machine of --real")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=US",
                        help="override an input, e.g. S_us=10 (what-if: a faster learner)")
    parser.add_argument("--default-rollouts", type=int,
                        help="rollouts per push of the chosen defaults (default: those of the "
                             "pushes learner_load recorded)")
    parser.add_argument("--default-overlap", choices=["on", "off"], default="off",
                        help="whether the default worker computes while its push travels")
    parser.add_argument("--out")
    parser.add_argument("--svg", help="the picture (SVG; a name ending in .png: PNG)")
    args = parser.parse_args()
    with open(args.capacity) as f:
        capacity = json.load(f)
    p = inputs_from(capacity)
    for item in args.set:
        name, value = item.split("=", 1)
        if name not in p:
            raise SystemExit(f"scaling_model: --set: required one of {sorted(p)}, got {name}")
        p[name] = float(value)
    p["overridden"] = args.set
    curves = [dict(curve(p, 1, False), name="today, R=1")]
    for rollouts in [1, 2, 4, 8, 16, 32]:
        curves.append(dict(curve(p, rollouts, True), name=f"pipelined, R={rollouts}"))
    rollouts = args.default_rollouts or p["recorded_rollouts_per_push"]
    defaults = dict(curve(p, rollouts, args.default_overlap == "on"),
                    name=f"chosen defaults (R={rollouts}, overlap {args.default_overlap})")
    needed = next((c for c in curves[1:] if speedup_at(c, 16) >= 12), None)
    # The learner demand per push that would give 12x at 16 workers today (R=1, no overlap).
    think = p["c_us"] + p["o_us"] + p["L_us"]
    s_needed = None
    lo, hi = 0.001, p["S_us"]
    if speedup_at(curves[0], 16) < 12:
        for _ in range(60):
            mid = (lo + hi) / 2
            x = mva(16, mid * 1e-6, think * 1e-6)
            lo, hi = (lo, mid) if x[-1] / x[0] < 12 else (mid, hi)
        s_needed = round(lo, 3)
    model = {"benchmark": "scaling_model", "inputs": p, "curves": curves,
             "speedup_at_16_today": speedup_at(curves[0], 16),
             "speedup_at_16_pipelined_R1": speedup_at(curves[1], 16),
             "target_12x_at_16_met_today": speedup_at(curves[0], 16) >= 12,
             "defaults": defaults, "speedup_at_16_defaults": speedup_at(defaults, 16),
             "target_12x_at_16_met_with_defaults": speedup_at(defaults, 16) >= 12,
             "learner_us_per_push_needed_for_12x_today": s_needed,
             "rollouts_needed_name": needed["name"] if needed else None,
             "capacity_load": capacity["machine"]}
    if args.real:
        with open(args.real) as f:
            real = json.load(f)
        base = next(s for s in real["summary"] if s["workers"] == 1)["median_steps_per_second"]
        pipelined = args.default_overlap == "on"
        here = lambda n: here_prediction(p, n, args.cores, rollouts, pipelined)
        base_model = here(1)
        model["check_here"] = [
            {"workers": s["workers"], "measured_steps_per_second": s["median_steps_per_second"],
             "model_steps_per_second": round(here(s["workers"])),
             "measured_speedup": round(s["median_steps_per_second"] / base, 3),
             "model_speedup": round(here(s["workers"]) / base_model, 3),
             "measured_waiting_share": s["median_worker_waiting_share"]}
            for s in real["summary"]]
        model["real_load"] = real["machine"]
    text = json.dumps(model, indent=1)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    else:
        print(text)
    if args.svg:
        draw(args.svg, model, args.real)


if __name__ == "__main__":
    sys.exit(main())
