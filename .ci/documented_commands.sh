#!/usr/bin/env bash
# Runs, as written, every `--smoke` and `--quick` command that the docs and the examples' headers
# name (issue 39: "every documented command runs as written"). Not part of `.ci/run`: the `--quick`
# ones take minutes each. `.ci/check_docs.py` fails CI when a doc names such a command that is not
# listed here.
#
#   .ci/documented_commands.sh [--smoke-only] [REPORT]
#
# Writes a Markdown table (command, exit status, wall time) to REPORT (default
# results/documented_commands.md), atomically, and exits non-zero if any command failed.
set -uo pipefail
cd "$(dirname "$0")/.."
smoke_only=false
if [[ "${1:-}" == "--smoke-only" ]]; then
    smoke_only=true
    shift
fi
report="${1:-results/documented_commands.md}"
# One command per line, exactly as the docs write it (the `--out` of the smokes included).
commands=(
    "cargo run --release --example static_maps -- --smoke"
    "cargo run --release --example dynamic_map -- --smoke"
    "cargo run --release --example shaping_ceiling -- --smoke --out /tmp/c"
    "cargo run --release --example shaping_weight -- --smoke --out /tmp/w"
    "cargo run --release --example potential_quality -- --smoke --out /tmp/q"
    "cargo run --release --example mover_observation -- --smoke --out /tmp/m"
    "cargo run --release --bin mapless -- benchmark --smoke"
    "cargo run --release --example static_maps -- --quick"
    "cargo run --release --example dynamic_map -- --quick"
    "cargo run --release --example shaping_ceiling -- --quick"
    "cargo run --release --example shaping_weight -- --quick"
)
# The build is not timed with the first command.
cargo build --release --examples --bin mapless --quiet || exit 1
mkdir -p "$(dirname "$report")" results/documented_commands
tmp="$(mktemp "${report}.XXXXXX")"
{
    echo "# Documented commands, run as written"
    echo
    echo "commit $(git rev-parse --short HEAD), $(date -u +%Y-%m-%dT%H:%MZ), $(nproc) cores; logs in results/documented_commands/"
    echo
    echo "| command | exit status | wall time |"
    echo "|---|---|---|"
} >"$tmp"
failed=0
for i in "${!commands[@]}"; do
    cmd="${commands[$i]}"
    if $smoke_only && [[ "$cmd" == *--quick* ]]; then
        continue
    fi
    log="results/documented_commands/$i.log"
    start=$SECONDS
    echo "== $cmd"
    bash -c "$cmd" >"$log" 2>&1
    rc=$?
    elapsed=$((SECONDS - start))
    [[ $rc -eq 0 ]] || failed=1
    printf '| `%s` | %d | %d min %02d s |\n' "$cmd" "$rc" $((elapsed / 60)) $((elapsed % 60)) >>"$tmp"
    echo "   exit $rc after ${elapsed} s (log $log)"
done
mv "$tmp" "$report"
cat "$report"
exit $failed
