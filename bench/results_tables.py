#!/usr/bin/env python3
"""Markdown tables for bench/RESULTS.md from the JSON of the service benchmarks.

  results_tables.py [--load F] [--model F] [--latency F] [--curve F] [--platform F] [--e2e F...]

--load: bench/learner_load; --model: bench/scaling_model.py (with --real); --latency and
--curve: bench/service_bench.py; --platform: bench/platform_bench --benchmark_format=json;
--e2e: the output of bench/e2e_bench.sh (one or more files, their summaries in one table,
"vs in-process" against the in-process row of the same game). Prints the tables; the prose
around them is written by hand.
"""

import argparse
import json


def fmt(value, digits=0):
    if value is None:
        return "-"
    if isinstance(value, float) and digits:
        return f"{value:,.{digits}f}"
    return f"{value:,.0f}" if isinstance(value, (int, float)) else str(value)


def load_table(load):
    print(f"Load average before / after: {load['machine']['load_before']} / "
          f"{load['machine']['load_after']}; {load['machine']['cpus']} cores "
          f"{load['machine']['cpu_model']}; transport {load['settings']['transport']}; "
          f"{load['settings']['repeats']} learner/bare pairs per K of "
          f"{load['settings']['seconds']} s each (medians); learner arguments: "
          f"`{load['settings']['learner_args'].strip() or '(defaults)'}`.\n")
    w = load["worker"]
    print(f"Worker alone (CPU): rule {w['rule_cpu_us_per_push']:.2f} us per "
          f"{w['env_steps_per_push']:.0f}-step rollout ({w['rule_steps_per_cpu_second']:,.0f} "
          f"steps per CPU second), encode {w['encode_cpu_us_per_push']:.2f} us, decode of a "
          f"weights reply {w['decode_weights_cpu_us']:.2f} us. Push frames "
          f"{load['model']['push_bytes_mean']:,.0f} B (mean of the recorded real pushes), "
          f"reply {load['model']['reply_bytes']:,} B.\n")
    print("| K | learner applied/s | env steps/s | bare replies/s | learner/bare | learner CPU us/push "
          "(all threads) | busiest thread us/push | bare CPU us/reply | client CPU us/push "
          "(learner) | stale |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for p in load["points"]:
        # The sample closest to the median share, for the per-push columns.
        sample = sorted(p["samples"], key=lambda s: s["learner"]["applied_per_second"])[
            len(p["samples"]) // 2]
        lrn, bare = sample["learner"], sample["bare"]
        print(f"| {p['clients']} | {fmt(p['learner_applied_per_second'])} | "
              f"{fmt(p['learner_env_steps_per_second'])} | {fmt(p['bare_replies_per_second'])} | "
              f"**{p['share']:.2f}** | **{p['learner_cpu_us_per_push']:.1f}** | "
              f"{lrn['server_busiest_thread_cpu_us_per_push']:.1f} | "
              f"{bare['server_cpu_us_per_push']:.1f} | {lrn['client_cpu_us_per_push']:.1f} | "
              f"{sum(s['learner']['stale'] for s in p['samples'])} |")
    t = load["targets"]
    print(f"\nTargets: CPU per push <= 10 us: worst {t['worst_learner_cpu_us_per_push']:.1f} us, "
          f"{'met' if t['cpu_met'] else '**not met**'}; learner/bare >= 0.8 at every K: worst "
          f"{t['worst_share']:.2f}, {'met' if t['share_met'] else '**not met**'}.\n")


def model_table(model):
    i = model["inputs"]
    print(f"Inputs: c = {i['c_us']:.1f} us (rule), o = {i['o_us']:.1f} us (worker codec and "
          f"transport), S = {i['S_us']:.1f} us (learner busiest thread per push at K = "
          f"{i['saturating_clients']}; all threads {i['S_all_us']:.1f} us), L = {i['L_us']:.1f} us "
          f"(fastest bare round trip).\n")
    print("| model | " + " | ".join(f"{n}" for n in [1, 2, 4, 8, 16, 32, 64]) +
          " | learner saturates at | steps/s at 1 / 16 workers |")
    print("| --- " * 10 + "|")
    for c in model["curves"] + ([model["defaults"]] if "defaults" in model else []):
        at = {q["workers"]: q["steps_per_second"] for q in c["points"]}
        print(f"| {c['name']} | " + " | ".join(f"{q['speedup']:.1f}x" for q in c["points"]) +
              f" | {c['saturation_workers']:.1f} workers | {at[1]:,} / {at[16]:,} |")
    print()
    if "check_here" in model:
        print("| workers here (2 cores) | measured steps/s | model steps/s | measured speed-up | "
              "model speed-up | workers waiting |")
        print("| --- | --- | --- | --- | --- | --- |")
        for r in model["check_here"]:
            print(f"| {r['workers']} | {fmt(r['measured_steps_per_second'])} | "
                  f"{fmt(r['model_steps_per_second'])} | {r['measured_speedup']:.2f} | "
                  f"{r['model_speedup']:.2f} | {fmt(r['measured_waiting_share'], 2)} |")
        print()


def latency_table(latency):
    print(f"Load before / after: {latency['machine']['load_before']} / "
          f"{latency['machine']['load_after']}; game {latency['game']}, 2 workers, "
          f"stall {latency['stall_ms']} ms; learner given --insecure: "
          f"{latency['learner_insecure_flag']}.\n")
    print("| round trip | loss | solved | median s to solved | max s | median steps/s | "
          "median env steps | median stale rejections | workers waiting |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for s in latency["summary"]:
        print(f"| {s['rtt_ms']:g} ms | {s['loss'] * 100:g}% | {s['solved']}/{s['runs']} | "
              f"{fmt(s['median_seconds'], 2)} | {fmt(s['max_seconds'], 2)} | "
              f"{fmt(s['median_steps_per_second'])} | {fmt(s['median_env_steps'])} | "
              f"{fmt(s['median_rejected_stale'])} | {fmt(s['median_worker_waiting_share'], 2)} |")
    print()


def curve_table(curve):
    print(f"Load before / after: {curve['machine']['load_before']} / "
          f"{curve['machine']['load_after']}; 2 workers on {curve['transport']}.\n")
    print("| game | CURVE | solved | median s to solved | median steps/s | learner CPU us/update "
          "| workers' CPU us/push |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for s in curve["summary"]:
        for mode in ["off", "on"]:
            m = s[mode]
            print(f"| {s['game']} | {mode} | {m['solved']}/{m['runs']} | "
                  f"{fmt(m['median_seconds'], 2)} | {fmt(m['median_steps_per_second'])} | "
                  f"{fmt(m['median_learner_cpu_us_per_update'], 1)} | "
                  f"{fmt(m['median_worker_cpu_us_per_push'], 1)} |")
    print()
    for s in curve["summary"]:
        off, on = s["off"], s["on"]
        cpu = None
        if off["median_learner_cpu_us_per_update"] and on["median_learner_cpu_us_per_update"]:
            cpu = ((on["median_learner_cpu_us_per_update"] + on["median_worker_cpu_us_per_push"])
                   / (off["median_learner_cpu_us_per_update"]
                      + off["median_worker_cpu_us_per_push"]))
        print(f"- {s['game']}: steps/s on/off {s.get('steps_per_second_on_over_off')}, "
              f"seconds to solved on/off {s.get('seconds_on_over_off')}, CPU per update "
              f"(learner + workers) on/off {cpu:.3f}" if cpu else "")
    print()


def platform_table(platform):
    names = {"BM_SystemCall": "a system call (getpid)",
             "BM_ThreadWakeupRoundTrip/0": "wake-up round trip, threads, same processor",
             "BM_ThreadWakeupRoundTrip/1": "wake-up round trip, threads, other processor",
             "BM_ProcessWakeupRoundTrip/0": "wake-up round trip, processes, same processor",
             "BM_ProcessWakeupRoundTrip/1": "wake-up round trip, processes, other processor"}
    print("| operation | wall us | CPU us (this thread) |")
    print("| --- | --- | --- |")
    for b in platform["benchmarks"]:
        name = b["name"].split("/iterations")[0]
        scale = {"ns": 1e-3, "us": 1.0, "ms": 1e3}[b["time_unit"]]
        print(f"| {names.get(name, name)} | {b['real_time'] * scale:.2f} | "
              f"{b['cpu_time'] * scale:.2f} |")
    print()


def e2e_table(paths):
    summaries = []
    for path in paths:
        with open(path) as f:
            summaries += [s for s in map(json.loads, filter(str.strip, f)) if s.get("summary")]
    base = {s["game"]: s for s in summaries if s["workers"] == 0}
    print("| game | run | solved | median s | median env steps | median steps/s | vs in-process | "
          "CPU us per env step | learner CPU us per push | workers waiting |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for s in summaries:
        if s["workers"] == 0:
            run = "in-process"
        else:
            run = f"{s['workers']} worker{'s' if s['workers'] > 1 else ''}"
            details = [f"pin {s['pin']}"] if s.get("pin") else []
            if s.get("worker_args"):
                details.append(s["worker_args"].replace("--", ""))
            if s["rollouts_per_push"] != "default":
                details.append(f"rollouts {s['rollouts_per_push']}")
            if details:
                run += " (" + ", ".join(details) + ")"
        ratio = (s["median_steps_per_second"] / base[s["game"]]["median_steps_per_second"]
                 if s["game"] in base else None)
        print(f"| {s['game']} | {run} | {s['solved']}/{s['runs']} | {s['median_seconds']:.3f} | "
              f"{s['median_env_steps']:,} | {s['median_steps_per_second']:,} | "
              f"{fmt(ratio, 2) if ratio else '-'} | {fmt(s['median_cpu_us_per_step'], 2)} | "
              f"{fmt(s['median_learner_us_per_push'])} | "
              f"{fmt(s['median_worker_waiting_share'], 2)} |")
    print()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    for name in ["load", "model", "latency", "curve", "platform"]:
        parser.add_argument("--" + name)
    parser.add_argument("--e2e", nargs="+")
    args = parser.parse_args()
    if args.e2e:
        e2e_table(args.e2e)
    for name, table in [("load", load_table), ("model", model_table), ("latency", latency_table),
                        ("curve", curve_table), ("platform", platform_table)]:
        path = getattr(args, name)
        if path:
            with open(path) as f:
                table(json.load(f))


if __name__ == "__main__":
    main()
