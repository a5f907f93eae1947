#!/usr/bin/env python3
"""Copies a problem set with every start configuration moved by DELTA rad on every joint: the
rollouts' sensitivity to rounding (README "Baseline": a release's moves between two runs are
rounding when the same release moves as far under a 1e-9 rad shift).
Usage: tools/perturb_starts.py IN.json OUT.json DELTA"""
import json
import os
import sys

if len(sys.argv) != 4:
    sys.exit(__doc__)
src, dst, delta = sys.argv[1], sys.argv[2], float(sys.argv[3])
with open(src) as f:
    data = json.load(f)
for i, problem in enumerate(data.get('problems', [])):
    if 'start' not in problem:
        sys.exit(f'{src}: problems[{i}] has no "start"')
    problem['start'] = [q + delta for q in problem['start']]
tmp = dst + '.tmp'
with open(tmp, 'w') as f:  # written atomically: a failed write leaves the old file
    json.dump(data, f)
os.replace(tmp, dst)
