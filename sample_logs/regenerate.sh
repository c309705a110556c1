#!/bin/sh
# Rebuild every sample log from the command lines in README.md (run from the repository root
# or from sample_logs/). Each line is run with --force; a line that fails stops the script.
set -eu
cd "$(dirname "$0")/.."
grep '^swaylab simulate ' sample_logs/README.md | while IFS= read -r cmd; do
    echo "+ $cmd --force" >&2
    sh -c "$cmd --force"
done
