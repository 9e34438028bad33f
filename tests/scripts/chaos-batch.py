#!/usr/bin/env python3
"""Run `launch/vtm sim --chaos` over worlds and seeds and tabulate the outcome.

usage: tests/scripts/chaos-batch.py OUT WORLD[,WORLD...] SEEDS FAULTS [TIME_SCALE]
  e.g. tests/scripts/chaos-batch.py /tmp/chaos minimal,small,default,middle 1-5 4

Each run gets its own namespace (two launches in one namespace disturb each
other), seed S for the world and the fault schedule (`--chaos S --faults N`).
Prints one line per run (verdict from vtm-score, crossings traversed, faults
injected and by which signal, restart times) and writes OUT/results.json.
A measurement aid for issue 10 (the "must show"), not a test: it asserts nothing.
A run is a livelock when it hits its time limit (`--time-limit`, wall-clock
seconds: 6x the world's fault-free simulated time over the time scale)."""
import json, os, re, subprocess, sys, time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
# Fault-free simulated seconds per world (services/vision/README.md, "Real pipeline", seed 1, time scale 4), for the time limit.
FAULT_FREE_S = {"minimal": 210, "small": 367, "default": 458, "middle": 665, "rosarium": 200, "large": 1300}


def seeds(spec):
    if "-" in spec:
        a, b = spec.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(x) for x in spec.split(",")]


def run(out, world, seed, faults, scale):
    d = os.path.join(out, "%s-s%d" % (world, seed))
    os.makedirs(d, exist_ok=True)
    limit = int(6 * FAULT_FREE_S.get(world, 1500) / float(scale))
    env = dict(os.environ, VTM_NS="chaosb%d%s%d" % (os.getpid(), world[:3], seed), VTM_LOG="warn")
    cmd = [os.path.join(ROOT, "launch", "vtm"), "sim", "--world", os.path.join(ROOT, "worlds", world + ".toml"),
           "--seed", str(seed), "--chaos", str(seed), "--faults", str(faults), "--time-scale", str(scale),
           "--time-limit", str(limit), "--progress", "lines", "--out", d]
    t0 = time.time()
    with open(d + ".log", "w") as log:
        rc = subprocess.call(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
    wall = time.time() - t0
    text = open(d + ".log", errors="replace").read()
    verdict = next((l for l in text.splitlines() if "map correct" in l or "map WRONG" in l or "map is wrong" in l), "")
    summary = ""
    if os.path.exists(os.path.join(d, "summary.txt")):
        lines = open(os.path.join(d, "summary.txt")).read().strip().splitlines()
        summary = lines[-1] if lines else ""
    m = re.search(r"(\d+) crossings traversed", summary)
    traversed = int(m.group(1)) if m else None
    faults_lines = [l for l in text.splitlines() if re.search(r"chaos: fault \d+/\d+", l)]
    kinds = [re.search(r"(SIGKILL|SIGSTOP) (\w+)", l).groups() for l in faults_lines if re.search(r"(SIGKILL|SIGSTOP) (\w+)", l)]
    restart = next((l.split("restart times:")[1].strip() for l in text.splitlines() if "restart times:" in l), "")
    rep = next((l for l in text.splitlines() if "chaos report" in l), "")
    return {"world": world, "seed": seed, "rc": rc, "correct": rc == 0 and "map correct" in verdict,
            "time_limit": rc == 3, "traversed": traversed, "faults": kinds, "report": rep.strip(),
            "restart_times": restart, "wall_s": round(wall, 1), "verdict": verdict.strip()}


def main():
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    out, worlds, seed_spec, faults = sys.argv[1], sys.argv[2].split(","), sys.argv[3], int(sys.argv[4])
    scale = sys.argv[5] if len(sys.argv) > 5 else "4"
    os.makedirs(out, exist_ok=True)
    results = []
    for w in worlds:
        for s in seeds(seed_spec):
            r = run(out, w, s, faults, scale)
            results.append(r)
            print("%-8s seed %d: %s, %s traversed, faults %s, restarts %s, rc %d, %.0f s wall" % (
                w, s, "correct" if r["correct"] else "NOT correct", r["traversed"],
                " ".join("%s:%s" % (k[1], k[0][3:]) for k in r["faults"]), r["restart_times"], r["rc"], r["wall_s"]),
                flush=True)
            json.dump(results, open(os.path.join(out, "results.json"), "w"), indent=1)
    ok = sum(r["correct"] for r in results)
    print("maps correct: %d of %d; time limits hit: %d" % (ok, len(results), sum(r["time_limit"] for r in results)))


if __name__ == "__main__":
    main()
