#!/usr/bin/env python3
"""Real-process service benchmarks: scaling, latency and the cost of CURVE.

  service_bench.py scaling --build build [--workers 1,2,4] [--seconds 6] [--repeats 3]
      N real taxi-worker processes and one taxi-learner on a private ipc:// endpoint (as
      `taxi train --workers N` runs them) for a fixed time (--stop-when-solved no): env
      steps/s, updates/s, the workers' waiting share and every process's CPU time. The
      points bench/scaling_model.py checks its model against.
  service_bench.py latency --build build [--rtt-ms 0,0.2,2,20] [--loss 0.01] [--seeds 3]
      (root) the learner and each of 2 workers in network namespaces of their own, joined
      through bench/latency_relay in a namespace of its own, which delays every chunk by
      RTT/2 each way; separately 1% loss (a chunk held 200 ms). Runs until solved:
      seconds to solved, steps/s, stale rejections. The namespaces are this script's own
      (named txrl<pid>...), removed when it ends, however it ends.
  service_bench.py curve --build build [--seeds 5] [--games classic,three]
      2 workers on tcp://127.0.0.1, CURVE on (keys from `taxi keygen`) against off, runs
      alternating, until solved: seconds to solved and steps/s.

Every subcommand prints one JSON object (or writes --out). Every process it starts is
killed at its deadline and reaped; --budget bounds the whole run in seconds.
"""

import argparse
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time

CHILDREN = []  # every Popen still running, killed on the way out


def kill_children():
    for child in CHILDREN:
        if child.poll() is None:
            child.kill()
    for child in CHILDREN:
        try:
            child.wait(timeout=5)
        except subprocess.TimeoutExpired:
            pass
    CHILDREN.clear()


def on_signal(signum, _frame):
    raise SystemExit(f"service_bench: stopped by signal {signum}")


def load_average():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def machine():
    model = "unknown"
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return {"cpus": os.cpu_count(), "cpu_model": model, "load_before": load_average()}


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(argv, folder, name, prefix=()):
    out = open(os.path.join(folder, name + ".out"), "w")
    err = open(os.path.join(folder, name + ".err"), "w")
    child = subprocess.Popen(list(prefix) + argv, stdout=out, stderr=err, stdin=subprocess.DEVNULL)
    child.name = name
    CHILDREN.append(child)
    return child


def reap(child, deadline):
    """Waits for `child` until `deadline` (time.monotonic), then kills it; returns
    (exit status, CPU seconds of its whole life)."""
    while True:
        pid, status, usage = os.wait4(child.pid, os.WNOHANG)
        if pid == child.pid:
            child.returncode = os.waitstatus_to_exitcode(status)
            CHILDREN.remove(child)
            return child.returncode, usage.ru_utime + usage.ru_stime
        if time.monotonic() > deadline:
            child.kill()
        time.sleep(0.01)


def last_json(path):
    try:
        with open(path) as f:
            lines = [line for line in f.read().splitlines() if line.startswith("{")]
        return json.loads(lines[-1]) if lines else None
    except (OSError, ValueError):
        return None


def learner_accepts(build, flag):
    text = subprocess.run([os.path.join(build, "learner/taxi-learner"), "--help"],
                          capture_output=True, text=True, timeout=20).stdout
    return flag in text


def run_service(build, endpoint_bind, endpoint_connect, workers, learner_args, worker_args,
                seed, timeout, learner_prefix=(), worker_prefixes=None, worker_extra=None):
    """One learner and `workers` workers; returns the learner's report, the workers'
    reports and the CPU seconds of each process."""
    folder = tempfile.mkdtemp(prefix="taxirl-svc-")
    learner = start([os.path.join(build, "learner/taxi-learner"), "--quiet", "--log-level", "warn",
                     "--progress-interval", "0", "--json", "--bind", endpoint_bind,
                     "--seed", str(seed), "--workers", str(workers)] + learner_args,
                    folder, "learner", learner_prefix)
    procs = []
    for k in range(1, workers + 1):
        prefix = worker_prefixes[k - 1] if worker_prefixes else ()
        connect = endpoint_connect(k) if callable(endpoint_connect) else endpoint_connect
        extra = worker_extra(k) if worker_extra else []
        procs.append(start([os.path.join(build, "worker/taxi-worker"), "--quiet", "--log-level",
                            "warn", "--json", "--connect", connect, "--id", f"w{k}",
                            "--seed", str(1000 * seed + k), "--give-up-after", "20"]
                           + worker_args + extra, folder, f"w{k}", prefix))
    deadline = time.monotonic() + timeout
    learner_exit, learner_cpu = reap(learner, deadline)
    worker_results = []
    for k, proc in enumerate(procs, start=1):
        code, cpu = reap(proc, max(deadline, time.monotonic()) + 5)
        report = last_json(os.path.join(folder, f"w{k}.out")) or {}
        report["exit"] = code
        report["cpu_seconds"] = round(cpu, 4)
        worker_results.append(report)
    report = last_json(os.path.join(folder, "learner.out"))
    errors = ""
    if report is None:
        with open(os.path.join(folder, "learner.err")) as f:
            errors = f.read()[-2000:]
    subprocess.run(["rm", "-rf", folder])
    return {"learner": report, "learner_exit": learner_exit, "learner_cpu_seconds":
            round(learner_cpu, 4), "workers": worker_results, "learner_errors": errors}


def summarize_run(result, **keys):
    learner = result["learner"] or {}
    workers = result["workers"]
    seconds = sum(w.get("seconds", 0) for w in workers)
    waiting = sum(w.get("seconds_waiting", 0) for w in workers)
    row = dict(keys)
    row.update({
        "solved": learner.get("solved"), "seconds": learner.get("seconds"),
        "env_steps": learner.get("env_steps"), "updates": learner.get("updates"),
        "steps_per_second": learner.get("steps_per_second"),
        "rejected_stale": learner.get("rejected_stale"),
        "stop_reason": learner.get("stop_reason"),
        "worker_waiting_share": round(waiting / seconds, 3) if seconds else None,
        "learner_cpu_seconds": result["learner_cpu_seconds"],
        "worker_cpu_seconds": round(sum(w.get("cpu_seconds", 0) for w in workers), 4),
        "learner_exit": result["learner_exit"],
        "worker_exits": [w.get("exit") for w in workers],
    })
    if learner.get("updates"):
        row["learner_cpu_us_per_update"] = round(1e6 * row["learner_cpu_seconds"]
                                                 / learner["updates"], 2)
        row["worker_cpu_us_per_push"] = round(1e6 * row["worker_cpu_seconds"]
                                              / learner["updates"], 2)
    if result["learner_errors"]:
        row["learner_errors"] = result["learner_errors"]
    return row


def median_of(rows, key):
    values = [r[key] for r in rows if r.get(key) is not None]
    return statistics.median(values) if values else None


# --- scaling: real workers here ----------------------------------------------------------

def cmd_scaling(args):
    rows = []
    counts = [int(n) for n in args.workers.split(",")]
    for repeat in range(args.repeats):
        order = counts if repeat % 2 == 0 else list(reversed(counts))
        for n in order:
            folder = tempfile.mkdtemp(prefix="taxirl-scale-")
            endpoint = f"ipc://{folder}/l.sock"
            result = run_service(
                args.build, endpoint, endpoint, n,
                ["--game", args.game, "--stop-when-solved", "no", "--max-steps", "0",
                 "--max-seconds", str(args.seconds)] + args.learner_args.split(),
                args.worker_args.split(), seed=repeat + 1, timeout=args.seconds + 30)
            subprocess.run(["rm", "-rf", folder])
            row = summarize_run(result, workers=n, repeat=repeat, game=args.game)
            rows.append(row)
            print(json.dumps(row), file=sys.stderr)
    summary = []
    for n in counts:
        group = [r for r in rows if r["workers"] == n]
        summary.append({"workers": n, "runs": len(group),
                        "median_steps_per_second": median_of(group, "steps_per_second"),
                        "median_worker_waiting_share": median_of(group, "worker_waiting_share"),
                        "median_learner_cpu_us_per_update":
                            median_of(group, "learner_cpu_us_per_update"),
                        "median_worker_cpu_us_per_push": median_of(group, "worker_cpu_us_per_push")})
    return {"benchmark": "scaling_real", "game": args.game,
            "seconds_per_run": args.seconds, "runs": rows, "summary": summary}


# --- latency: network namespaces and the relay ------------------------------------------

class Namespaces:
    """The learner's, the relay's and each worker's network namespace, veth pairs between
    the relay's and each other one: 10.231.0.1 (learner) - 10.231.0.2 (relay), and
    10.231.K.1 (worker K) - 10.231.K.2 (relay). Removed by close(), also after a failure."""

    def __init__(self, workers):
        self.tag = f"txrl{os.getpid() % 100000}"
        self.learner, self.relay = self.tag + "l", self.tag + "r"
        self.workers = [f"{self.tag}w{k}" for k in range(1, workers + 1)]
        self.made = []
        try:
            for ns in [self.learner, self.relay] + self.workers:
                self.ip("netns", "add", ns)
                self.made.append(ns)
                self.ip("-n", ns, "link", "set", "lo", "up")
            for index, ns in enumerate([self.learner] + self.workers):
                outer, inner = f"{self.tag}a{index}", f"{self.tag}b{index}"
                self.ip("link", "add", outer, "type", "veth", "peer", "name", inner)
                self.ip("link", "set", outer, "netns", ns)
                self.ip("link", "set", inner, "netns", self.relay)
                self.ip("-n", ns, "addr", "add", f"10.231.{index}.1/30", "dev", outer)
                self.ip("-n", self.relay, "addr", "add", f"10.231.{index}.2/30", "dev", inner)
                self.ip("-n", ns, "link", "set", outer, "up")
                self.ip("-n", self.relay, "link", "set", inner, "up")
        except BaseException:
            self.close()
            raise

    @staticmethod
    def ip(*argv):
        subprocess.run(["ip"] + list(argv), check=True, timeout=20)

    @staticmethod
    def exec_prefix(ns):
        return ("ip", "netns", "exec", ns)

    def close(self):
        for ns in reversed(self.made):
            subprocess.run(["ip", "netns", "del", ns], timeout=20)  # its veth ends go with it
        self.made = []


def cmd_latency(args):
    if os.geteuid() != 0:
        raise SystemExit("service_bench latency: needs root (ip netns); run it as root or in CI")
    insecure = ["--insecure"] if learner_accepts(args.build, "--insecure") else []
    settings = [{"rtt_ms": float(r), "loss": 0.0} for r in args.rtt_ms.split(",")]
    if args.loss > 0:
        settings.append({"rtt_ms": args.loss_rtt_ms, "loss": args.loss})
    port = 5555
    rows = []
    namespaces = Namespaces(2)
    try:
        for setting in settings:
            for seed in range(1, args.seeds + 1):
                relay_stats = tempfile.mktemp(prefix="taxirl-relay-", suffix=".json")
                relay = start([os.path.join(args.build, "bench/latency_relay"),
                               "--listen", f"0.0.0.0:{port}", "--connect", f"10.231.0.1:{port}",
                               "--one-way-ms", str(setting["rtt_ms"] / 2), "--loss",
                               str(setting["loss"]), "--stall-ms", str(args.stall_ms),
                               "--seed", str(seed), "--stats", relay_stats],
                              tempfile.gettempdir(), f"relay-{os.getpid()}",
                              namespaces.exec_prefix(namespaces.relay))
                result = run_service(
                    args.build, f"tcp://10.231.0.1:{port}",
                    lambda k: f"tcp://10.231.{k}.2:{port}", 2,
                    ["--game", args.game, "--max-seconds", str(args.max_seconds)] + insecure
                    + args.learner_args.split(),
                    args.worker_args.split(), seed=seed, timeout=args.max_seconds + 30,
                    learner_prefix=namespaces.exec_prefix(namespaces.learner),
                    worker_prefixes=[namespaces.exec_prefix(ns) for ns in namespaces.workers])
                relay.send_signal(signal.SIGTERM)
                reap(relay, time.monotonic() + 5)
                row = summarize_run(result, game=args.game, seed=seed, **setting)
                row["relay"] = last_json(relay_stats)
                if os.path.exists(relay_stats):
                    os.remove(relay_stats)
                rows.append(row)
                print(json.dumps(row), file=sys.stderr)
    finally:
        kill_children()
        namespaces.close()
    summary = []
    for setting in settings:
        group = [r for r in rows if r["rtt_ms"] == setting["rtt_ms"] and r["loss"] == setting["loss"]]
        summary.append(dict(setting, runs=len(group), solved=sum(bool(r["solved"]) for r in group),
                            median_seconds=median_of(group, "seconds"),
                            max_seconds=max((r["seconds"] or 0) for r in group),
                            median_steps_per_second=median_of(group, "steps_per_second"),
                            median_env_steps=median_of(group, "env_steps"),
                            median_rejected_stale=median_of(group, "rejected_stale"),
                            median_worker_waiting_share=median_of(group, "worker_waiting_share")))
    return {"benchmark": "latency", "game": args.game, "workers": 2,
            "stall_ms": args.stall_ms, "learner_insecure_flag": bool(insecure),
            "runs": rows, "summary": summary}


# --- CURVE on against off ---------------------------------------------------------------

def cmd_curve(args):
    taxi = os.path.join(args.build, "deploy/taxi")
    keys = tempfile.mkdtemp(prefix="taxirl-keys-")
    try:
        for name in ["learner", "w1", "w2"]:
            subprocess.run([taxi, "keygen", "--out", keys, "--name", name, "--quiet"],
                           check=True, timeout=20, capture_output=True)
        allowed = os.path.join(keys, "allowed")
        with open(allowed, "w") as out:
            for name in ["w1", "w2"]:
                with open(os.path.join(keys, name + ".pub")) as f:
                    out.write(f.read())
        rows = []
        for game in args.games.split(","):
            for seed in range(1, args.seeds + 1):
                modes = ["off", "on"] if seed % 2 else ["on", "off"]
                for mode in modes:
                    endpoint = f"tcp://127.0.0.1:{free_port()}"
                    learner_args = ["--game", game, "--max-seconds", str(args.max_seconds)]
                    worker_extra = None
                    if mode == "on":
                        learner_args += ["--curve-key", os.path.join(keys, "learner.key"),
                                         "--curve-allowed", allowed]
                        worker_extra = lambda k: ["--curve-key", os.path.join(keys, f"w{k}.key"),
                                                  "--curve-server-key",
                                                  os.path.join(keys, "learner.pub")]
                    result = run_service(args.build, endpoint, endpoint, 2,
                                         learner_args + args.learner_args.split(),
                                         args.worker_args.split(), seed=seed,
                                         timeout=args.max_seconds + 30, worker_extra=worker_extra)
                    row = summarize_run(result, game=game, seed=seed, curve=mode)
                    rows.append(row)
                    print(json.dumps(row), file=sys.stderr)
    finally:
        subprocess.run(["rm", "-rf", keys])
    summary = []
    for game in args.games.split(","):
        entry = {"game": game}
        for mode in ["off", "on"]:
            group = [r for r in rows if r["game"] == game and r["curve"] == mode]
            entry[mode] = {"runs": len(group), "solved": sum(bool(r["solved"]) for r in group),
                           "median_seconds": median_of(group, "seconds"),
                           "median_steps_per_second": median_of(group, "steps_per_second"),
                           "median_learner_cpu_us_per_update":
                               median_of(group, "learner_cpu_us_per_update"),
                           "median_worker_cpu_us_per_push":
                               median_of(group, "worker_cpu_us_per_push")}
        off, on = entry["off"], entry["on"]
        if off["median_steps_per_second"] and on["median_steps_per_second"]:
            entry["steps_per_second_on_over_off"] = round(
                on["median_steps_per_second"] / off["median_steps_per_second"], 3)
        if off["median_seconds"] and on["median_seconds"]:
            entry["seconds_on_over_off"] = round(on["median_seconds"] / off["median_seconds"], 3)
        summary.append(entry)
    return {"benchmark": "curve_cost", "workers": 2, "transport": "tcp://127.0.0.1",
            "runs": rows, "summary": summary}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--budget", type=float, default=3600,
                        help="seconds after which the whole run is stopped")
    common.add_argument("--out", help="write the JSON here instead of stdout")
    common.add_argument("--build", default="build")
    common.add_argument("--learner-args", default="", help="more taxi-learner arguments")
    common.add_argument("--worker-args", default="", help="more taxi-worker arguments")
    scaling = sub.add_parser("scaling", parents=[common])
    scaling.add_argument("--workers", default="1,2,4")
    scaling.add_argument("--seconds", type=float, default=6)
    scaling.add_argument("--repeats", type=int, default=3)
    scaling.add_argument("--game", default="three")
    latency = sub.add_parser("latency", parents=[common])
    latency.add_argument("--rtt-ms", default="0,0.2,2,20")
    latency.add_argument("--loss", type=float, default=0.01)
    latency.add_argument("--loss-rtt-ms", type=float, default=0.2,
                         help="the round trip of the loss setting")
    latency.add_argument("--stall-ms", type=float, default=200)
    latency.add_argument("--seeds", type=int, default=3)
    latency.add_argument("--game", default="classic")
    latency.add_argument("--max-seconds", type=float, default=120)
    curve = sub.add_parser("curve", parents=[common])
    curve.add_argument("--seeds", type=int, default=5)
    curve.add_argument("--games", default="classic,three")
    curve.add_argument("--max-seconds", type=float, default=60)
    args = parser.parse_args()
    for signum in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(signum, on_signal)
    signal.signal(signal.SIGALRM, on_signal)
    signal.alarm(int(args.budget))
    info = machine()
    try:
        result = {"scaling": cmd_scaling, "latency": cmd_latency, "curve": cmd_curve}[
            args.command](args)
    finally:
        kill_children()
    info["load_after"] = load_average()
    result["machine"] = info
    result["command"] = " ".join(sys.argv)
    text = json.dumps(result, indent=1)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    else:
        print(text)


if __name__ == "__main__":
    main()
