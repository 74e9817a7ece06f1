"""What compare_pycma.py and compare_pymoo.py share: the Rust side's binary and the table file they write."""

import json
import os
import subprocess
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINARY = os.path.join(ROOT, "target", "release", "examples", "benchmark")
HERE = os.path.dirname(os.path.abspath(__file__))


def build_benchmark():
    """Builds the Rust side (`cargo build --release -p evo --example benchmark`)."""
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "evo", "--example", "benchmark"],
        cwd=ROOT,
        check=True,
    )


def run_benchmark(args):
    """Runs the Rust side with `args` and returns its JSON lines as dicts."""
    out = subprocess.run([BINARY] + args, capture_output=True, text=True, check=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def write_report(path, what, command, markdown_table, rows):
    """Writes `what` (a sentence), the command and date, the table and the raw rows to `path`."""
    header = f"{what} (written by `{command}` on {time.strftime('%Y-%m-%d')}).\n\n"
    with open(path, "w") as f:
        f.write(header + markdown_table + "\n\nRaw results (JSON lines):\n\n```\n")
        for row in rows:
            f.write(json.dumps(row) + "\n")
        f.write("```\n")
