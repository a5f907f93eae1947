#!/usr/bin/env bash
# Train on a scene mix with held-out splits of every source (issue 24), then evaluate the policy
# against pure fabrics (ideal tracking, both rows) per source; prints the markdown table and writes
# it to OUT/results.md, and the per-problem outcomes of both rows to OUT/outcomes.md.
#
#   tools/train_mix.sh CONFIG OUT [--resume] [--steps N] [--eval-only] [--policy FILE.safetensors] [--validation]
#                     [--family-seed K]
#
# --eval-only evaluates OUT/policy.safetensors without training; --policy evaluates another export
# (e.g. the committed examples/trainer/results/panda_mix/policy.safetensors) and implies --eval-only.
#
# Sources and their splits (written to build/mix/ROBOT/, the paths the configs name):
#   - dataset (Panda only, ../shared/data's MotionBenchMaker scenes): each scene's 100 problems
#     imported with `fabrics-mbm-import --hold-out 3`: 67 train (mbm_SCENE.train.json, the
#     config's "dataset") and 33 held out (mbm_SCENE.test.json, every third problem);
#   - procedural families (forest, shelves, flying): the training pool draws them from the config's
#     seed (derive_seed(seed, 0x900D)); held out are `fabrics-scenes --seed 7`, 100 problems each.
# --validation (with --eval-only or --policy) evaluates on a validation split instead, for choices
# made before the held-out sets are looked at: the dataset's train problems (mbm_SCENE.train.json,
# which the policy trained on) and the families drawn with `fabrics-scenes --seed 8`.
# --family-seed K (with --eval-only or --policy) draws the held-out families with seed K instead of
# 7 (a further held-out set, e.g. one never looked at while choosing); the dataset keeps its split.
# The in-training evaluations (the learning curve) use the same held-out files, at most
# eval_limit problems of them; the final policy is the one reported (no selection by the curve).
# Needs the release build (cmake --workflow --preset release).
set -euo pipefail
cd "$(dirname "$0")/.."
CONFIG=$1 OUT=$2
shift 2
resume=() eval_only=0 steps=() policy= validation=0 family_seed_opt=
while [[ $# -gt 0 ]]; do
  case $1 in
    --resume) resume=(--resume) ;;
    --eval-only) eval_only=1 ;;
    --steps) steps=(--steps "$2"); shift ;;
    --policy) policy=$2 eval_only=1; shift ;;
    --validation) validation=1 ;;
    --family-seed) family_seed_opt=$2; shift ;;
    *) echo "train_mix.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
B=build/release
if [[ $validation == 1 && $eval_only == 0 ]]; then echo "train_mix.sh: --validation needs --eval-only or --policy" >&2; exit 2; fi
split=test family_seed=7 mbm_split=test
if [[ $validation == 1 ]]; then split=val family_seed=8 mbm_split=train; fi
if [[ -n $family_seed_opt ]]; then
  if [[ $eval_only == 0 || $validation == 1 ]]; then echo "train_mix.sh: --family-seed needs --eval-only or --policy, and no --validation" >&2; exit 2; fi
  [[ $family_seed_opt =~ ^[0-9]+$ ]] || { echo "train_mix.sh: --family-seed needs a whole number" >&2; exit 2; }
  split=test$family_seed_opt family_seed=$family_seed_opt
fi
policy=${policy:-$OUT/policy.safetensors}
robot=$(sed -n 's/^ *"robot": *"\([a-z0-9]*\)".*/\1/p' "$CONFIG" | head -1)
robot=${robot:-panda}
SETS=build/mix/$robot
mkdir -p "$SETS" "$OUT"
tests=()
MBM=../shared/data/problems/mbm/panda
if [[ $robot == panda ]]; then
  if [[ -d $MBM ]]; then
    for s in bookshelf_small bookshelf_tall bookshelf_thin box cage table_pick; do
      $B/tools/fabrics-mbm-import --scene-dir "$MBM/${s}_panda" --out "$SETS/mbm_$s.train.json" \
        --hold-out 3 "$SETS/mbm_$s.test.json" > /dev/null
      tests+=("mbm_$s.$mbm_split")
    done
  else
    echo "train_mix.sh: $MBM not found: the dataset source is skipped (and a config naming its files fails)" >&2
  fi
fi
for f in forest shelves flying; do
  $B/tools/fabrics-scenes --family "$f" --count 100 --seed $family_seed --robot "$robot" --out "$SETS/$f.$split.json" > /dev/null
  tests+=("$f.$split")
done
evals=()
for t in "${tests[@]}"; do evals+=(--eval-problems "$SETS/$t.json"); done
if [[ $eval_only == 0 ]]; then
  $B/examples/trainer --config "$CONFIG" --out "$OUT" "${evals[@]}" "${resume[@]}" "${steps[@]}"
fi
names=()
for t in "${tests[@]}"; do
  n=${t%.*}  # the source's name in OUT and in the tables
  names+=("$n")
  $B/tools/fabrics-eval --problems "$SETS/$t.json" --sim ideal --jobs 2 --quiet --json "$OUT/$n.fabrics.json" \
    --records "$OUT/$n.fabrics.jsonl"
  $B/tools/fabrics-eval --problems "$SETS/$t.json" --sim ideal --jobs 2 --quiet --json "$OUT/$n.policy.json" \
    --records "$OUT/$n.policy.jsonl" --policy "$policy"
done
label=held-out
[[ $validation == 1 ]] && label=validation
[[ -n $family_seed_opt ]] && label="held-out (families of seed $family_seed_opt)"
LABEL=$label python3 - "$OUT" "${names[@]}" <<'EOF' | tee "$OUT/results.md"
import json, sys
out, tests = sys.argv[1], sys.argv[2:]
import os
print(f"| {os.environ['LABEL']} source | problems | fabrics: success / strict / collision | policy + fabrics: success / strict / collision | Δ success |")
print("|---|---|---|---|---|")
pct = lambda x: f"{100 * x:.0f} %"
rows = []
for t in tests:
    f = json.load(open(f"{out}/{t}.fabrics.json")); p = json.load(open(f"{out}/{t}.policy.json"))
    rows.append((t, f, p))
    print(f"| {t} | {f['problems']} | {pct(f['success_keypoint'])} / {pct(f['success_strict'])} / {pct(f['collision'])} | "
          f"{pct(p['success_keypoint'])} / {pct(p['success_strict'])} / {pct(p['collision'])} | "
          f"{100 * (p['success_keypoint'] - f['success_keypoint']):+.0f} |")
def avg(group, key, which):
    return sum(r[which][key] for r in group) / len(group)
groups = [(f"mean over {os.environ['LABEL']} sets", rows)]
mbm = [r for r in rows if r[0].startswith("mbm_")]
if mbm:
    # Sources as the issue counts them: the dataset (its scenes pooled) and each procedural family.
    pooled = lambda key, w: sum(r[w][key] * r[w]["problems"] for r in mbm) / sum(r[w]["problems"] for r in mbm)
    srcs = [("dataset", {k: pooled(k, 1) for k in ("success_keypoint", "success_strict", "collision")},
             {k: pooled(k, 2) for k in ("success_keypoint", "success_strict", "collision")})]
    srcs += [(r[0], r[1], r[2]) for r in rows if not r[0].startswith("mbm_")]
    groups.append(("mean over sources (dataset pooled, families)", srcs))
for name, g in groups:
    print(f"| **{name}** | | {pct(avg(g, 'success_keypoint', 1))} / {pct(avg(g, 'success_strict', 1))} / {pct(avg(g, 'collision', 1))} | "
          f"{pct(avg(g, 'success_keypoint', 2))} / {pct(avg(g, 'success_strict', 2))} / {pct(avg(g, 'collision', 2))} | "
          f"{100 * (avg(g, 'success_keypoint', 2) - avg(g, 'success_keypoint', 1)):+.1f} |")
EOF
# Per problem, the two rows' outcomes (OUT/outcomes.md): both succeed, the policy gains or loses a
# problem, or neither succeeds; of the last, whether the policy changed the motion at all (its path
# length differs from pure fabrics': it took over) or never took over.
LABEL=$label python3 - "$OUT" "${names[@]}" <<'EOF' | tee "$OUT/outcomes.md"
import json, sys
out, tests = sys.argv[1], sys.argv[2:]
import os
print(f"| {os.environ['LABEL']} source | both succeed | policy gains | policy loses | neither: policy took over / never did |")
print("|---|---|---|---|---|")
for t in tests:
    rec = lambda w: [json.loads(l) for l in open(f"{out}/{t}.{w}.jsonl")]
    f, p = rec("fabrics"), rec("policy")
    if [r["name"] for r in f] != [r["name"] for r in p]:
        sys.exit(f"{t}: the two rows' records name different problems")
    ok = lambda r: r["success_keypoint"]
    moved = lambda a, b: abs(a["path_length"] - b["path_length"]) > 1e-9
    neither = [(a, b) for a, b in zip(f, p) if not ok(a) and not ok(b)]
    took = sum(moved(a, b) for a, b in neither)
    print(f"| {t} | {sum(ok(a) and ok(b) for a, b in zip(f, p))} | {sum(not ok(a) and ok(b) for a, b in zip(f, p))} | "
          f"{sum(ok(a) and not ok(b) for a, b in zip(f, p))} | {took} / {len(neither) - took} |")
EOF
