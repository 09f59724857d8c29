#!/bin/bash
# Growth of N = 1000, mu = 1, seed 0 (default parameters) by two checkouts, alternately,
# REPS runs each (default 2): wall and CPU seconds of tp.grow after a warm-up (kernels compiled), and a
# hash of the pile (positions, contact forces, iterations) to show the piles are the same.
#   [REPS=3] benchmarks/growth_ab.sh /path/to/main /path/to/this   (each with its own .venv)
A=${1:?checkout A}; B=${2:?checkout B}
CODE='import time, hashlib, taichipile as tp
tp.grow(n=3)
c = time.process_time(); t = time.perf_counter()
p = tp.grow(n=1000, mu=1.0, seed=0)
w = time.perf_counter() - t; cpu = time.process_time() - c
h = hashlib.sha256(p.x.tobytes() + p.contacts.force.tobytes() + p.log["iterations"].tobytes())
print(f"wall {w:.2f} cpu {cpu:.2f} hash {h.hexdigest()[:12]}")'
for i in $(seq "${REPS:-2}"); do
  for d in "$A" "$B"; do
    echo "$d: $(cd "$d" && "$d/.venv/bin/python" -c "$CODE" 2>/dev/null | tail -1)  load $(cut -d' ' -f1 /proc/loadavg)"
  done
done
