#!/usr/bin/env python3
"""CTest smoke test of the service benchmark instruments (no timing asserts, no root).

  smoke_test.py --build BUILD_DIR

1. learner_load on tiny settings against the real taxi-learner and its bare server: the
   JSON parses, has a point per client count, and the learner applied the replayed real
   pushes (a protocol change that makes the learner refuse them fails here).
2. latency_relay between a loopback echo server and a client, delayed and with every chunk
   "lost": the bytes come back intact and in order, and the counters say what passed.
3. scaling_model.py reads (1)'s JSON and writes a model with every worker count.
"""

import argparse
import json
import os
import random
import socket
import subprocess
import sys
import tempfile
import threading

WANTED_POINT_KEYS = {"clients", "learner_applied_per_second", "bare_replies_per_second",
                     "share", "learner_cpu_us_per_push", "samples"}


def fail(message):
    print("smoke_test: FAILED: " + message, file=sys.stderr)
    sys.exit(1)


def check_learner_load(build, folder):
    out = os.path.join(folder, "load.json")
    subprocess.run([os.path.join(build, "bench/learner_load"), "--learner",
                    os.path.join(build, "learner/taxi-learner"), "--clients", "1,2",
                    "--seconds", "0.3", "--warmup", "0.1", "--worker-seconds", "0.05",
                    "--recorded-pushes", "4", "--out", out], check=True, timeout=60)
    with open(out) as f:
        load = json.load(f)
    points = load["points"]
    if [p["clients"] for p in points] != [1, 2]:
        fail(f"wanted points for 1 and 2 clients, got {[p['clients'] for p in points]}")
    for point in points:
        missing = WANTED_POINT_KEYS - point.keys()
        if missing:
            fail(f"point K={point['clients']} lacks {sorted(missing)}")
        learner = point["samples"][0]["learner"]
        if learner.get("failure"):
            fail(f"K={point['clients']}: {learner['failure']}")
        if learner["applied"] < 1:
            fail(f"K={point['clients']}: the learner applied none of {learner['replies']} pushes")
        if point["samples"][0]["bare"]["replies"] < 1:
            fail(f"K={point['clients']}: the bare server answered nothing")
    if load["worker"]["rule_cpu_us_per_push"] <= 0 or load["model"]["env_steps_per_push"] <= 0:
        fail("the worker's rule was not timed")
    return out


def echo_server(listener):
    connection, _ = listener.accept()
    with connection:
        while True:
            data = connection.recv(65536)
            if not data:
                break
            connection.sendall(data)


def check_relay(build, folder, loss):
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    echo = threading.Thread(target=echo_server, args=(listener,), daemon=True)
    echo.start()
    stats = os.path.join(folder, "relay.json")
    relay = subprocess.Popen([os.path.join(build, "bench/latency_relay"), "--listen",
                              "127.0.0.1:0", "--connect",
                              f"127.0.0.1:{listener.getsockname()[1]}", "--one-way-ms", "2",
                              "--loss", str(loss), "--stall-ms", "5", "--stats", stats],
                             stdout=subprocess.PIPE, text=True)
    try:
        line = relay.stdout.readline().split()
        if line[:2] != ["listening", "on"]:
            fail(f"the relay said {line}, wanted 'listening on HOST:PORT'")
        host, port = line[2].rsplit(":", 1)
        payload = random.Random(7).randbytes(300_000)
        received = bytearray()
        with socket.create_connection((host, int(port)), timeout=20) as client:
            sender = threading.Thread(target=client.sendall, args=(payload,))
            sender.start()
            while len(received) < len(payload):
                chunk = client.recv(65536)
                if not chunk:
                    break
                received += chunk
            sender.join()
        if bytes(received) != payload:
            fail(f"the relay returned {len(received)} bytes, not the {len(payload)} sent in order")
    finally:
        relay.terminate()
        relay.wait(timeout=20)
    with open(stats) as f:
        counters = json.load(f)
    if counters["bytes_to_server"] != len(payload) or counters["bytes_to_client"] != len(payload):
        fail(f"relay counters {counters} do not count {len(payload)} bytes each way")
    if loss >= 1 and counters["stalls"] != counters["chunks"]:
        fail(f"with loss 1 every chunk stalls, got {counters}")


def check_model(folder, load_json):
    out = os.path.join(folder, "model.json")
    here = os.path.dirname(os.path.abspath(__file__))
    subprocess.run([sys.executable, os.path.join(here, "scaling_model.py"), "--capacity",
                    load_json, "--out", out], check=True, timeout=60)
    with open(out) as f:
        model = json.load(f)
    workers = [p["workers"] for p in model["curves"][0]["points"]]
    if workers != [1, 2, 4, 8, 16, 32, 64]:
        fail(f"model worker counts {workers}")
    if model["curves"][0]["points"][0]["speedup"] != 1.0:
        fail("the model's speed-up at 1 worker is not 1")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--build", required=True)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="taxirl-bench-smoke-") as folder:
        load_json = check_learner_load(args.build, folder)
        check_relay(args.build, folder, loss=0.0)
        check_relay(args.build, folder, loss=1.0)
        check_model(folder, load_json)
    print("smoke_test: ok")


if __name__ == "__main__":
    main()
