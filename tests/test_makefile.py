"""The Makefile's study targets run scripts that exist, with options those scripts accept."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(shutil.which("make") is None, reason="no make on this machine")
def test_every_make_target_runs_a_script_of_the_repo_with_accepted_options():
    targets = re.findall(r"^([a-z]+):", (ROOT / "Makefile").read_text(), flags=re.M)
    assert {"test", "paper", "mcalister", "hierarchy", "bench"} <= set(targets)
    for target in targets:
        out = subprocess.run(
            ["make", "-n", target, f"PYTHON={sys.executable}"], cwd=ROOT, capture_output=True, text=True, check=True
        )
        cmd = out.stdout.strip().split("|")[0].split()
        assert cmd[0] == sys.executable, out.stdout
        if cmd[1] == "-m":
            continue
        assert (ROOT / cmd[1]).is_file(), cmd
        # the script accepts the target's options: argparse exits 0 on --help with them given
        subprocess.run(cmd + ["--help"], cwd=ROOT, capture_output=True, text=True, check=True, timeout=120)
