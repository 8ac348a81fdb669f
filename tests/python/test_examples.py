"""The Python examples run as a user would run them, on the small scenario."""

import os
import re
import subprocess
import sys

import fieldsense


def example(source_dir, name, *args):
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, str(source_dir / "examples" / "python" / name), *args], env=env,
                         check=True, capture_output=True, text=True).stdout
    return out


def test_own_loop_captures_and_plots(source_dir, truth_cache, tmp_path):
    png = tmp_path / "own.png"
    out = example(source_dir, "own_loop.py", "--config", str(source_dir / "configs" / "small.yaml"),
                  "--set", "ground_truth.cache_dir=" + truth_cache, "--until", "30", "-o", str(png))
    m = re.search(r"([\d.]+) s simulated, (\d+) captures; mean exterior error ([\d.]+) K", out)
    assert m, out
    assert float(m.group(1)) >= 29.9 and int(m.group(2)) >= 5 and 0 < float(m.group(3)) < 300
    assert png.stat().st_size > 10000


def test_read_run_reads_a_run_directory(source_dir, small_overrides, tmp_path):
    run = fieldsense.run(str(source_dir / "configs" / "small.yaml"), output=str(tmp_path / "run"), overrides=small_overrides)
    png = tmp_path / "run.png"
    out = example(source_dir, "read_run.py", run["directory"], "-o", str(png))
    m = re.search(r"(\d+) captures over (\d+) control points; mean \|error\| ([\d.]+) K", out)
    assert m and int(m.group(1)) == run["captures"], out
    assert png.stat().st_size > 10000
