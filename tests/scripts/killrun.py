#!/usr/bin/env python3
"""Run launch/vtm sim in its own namespace and SIGKILL services at chosen vision phases.
usage: tests/scripts/killrun.py WORLD SEED OUT PLAN
PLAN: service:Phase:minseq,... (kill service when vision-state.json shows Phase
after report minseq; Phase is a GenavState variant: Traverse, Approach, Wait,
Turn, Depart, Search, Return) or "none". Prints each kill, the restart time, and
the summary. A measurement aid for issue 10 (no assertions)."""
import json, os, subprocess, sys, time
world, seed, out, plan = sys.argv[1:5]
ns = "recovmeas%d" % os.getpid()
rd = os.path.join(os.environ.get("XDG_RUNTIME_DIR") or "/tmp", "vtm-" + ns) if os.environ.get("XDG_RUNTIME_DIR") else "/tmp/vtm-%d-%s" % (os.getuid(), ns)
env = dict(os.environ, VTM_NS=ns, VTM_LOG="warn")
t0 = time.time()
p = subprocess.Popen(["launch/vtm", "sim", "--world", world, "--seed", seed, "--time-scale", "4", "--out", out],
                     env=env, cwd=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."), stdout=open(out + ".log", "w"), stderr=subprocess.STDOUT)
def status():
    try: return json.load(open(os.path.join(rd, "launch-status.json")))
    except Exception: return None
def pid(svc):
    st = status()
    if not st: return None
    for s in st["services"]:
        if s["name"] == svc and s["state"] == "running": return s["pid"]
def phase():
    try: v = json.load(open(os.path.join(rd, "vision-state.json")))
    except Exception: return None, 0
    s = v["genav"]["state"]
    return (s if isinstance(s, str) else next(iter(s))), v["genav"]["seq"]
steps = [] if plan == "none" else [x.split(":") for x in plan.split(",")]
for svc, ph, mins in steps:
    deadline = time.time() + 400
    while time.time() < deadline and p.poll() is None:
        f, seq = phase()
        if f == ph and seq >= int(mins) and pid(svc): break
        time.sleep(0.02)
    if p.poll() is not None: print("run ended before", svc, ph); break
    old = pid(svc); tk = time.time()
    os.kill(old, 9)
    while time.time() < tk + 20:
        n = pid(svc)
        if n and n != old: break
        time.sleep(0.005)
    print("%6.1f s: killed %s pid %d in %s (seq %d); back as %s after %.3f s" % (tk - t0, svc, old, ph, seq, n, time.time() - tk), flush=True)
rc = p.wait(timeout=3000)
print("rc", rc, "wall %.0f s" % (time.time() - t0))
print(open(os.path.join(out, "summary.txt")).read().strip() if os.path.exists(os.path.join(out, "summary.txt")) else "no summary")
