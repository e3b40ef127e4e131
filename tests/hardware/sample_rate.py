"""Measure evogait record's full-sample rate on the emulated bus (not a test).

    PYTHONPATH=src python tests/hardware/sample_rate.py [--cycles 8]

Records the small test gait (tests/hardware/hw_helpers.py, 24 ms rows) at 1 Mbps on the
pseudo-terminal emulator, sampling 18, 12 and 1 servo(s), and prints full samples/s,
the median time of one READ (36..42) and the latest goal row; then the same for ``play``
(no reads), the baseline for lateness.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from click.testing import CliRunner

sys.path.insert(0, str(Path(__file__).parent))
from ax12_emulator import AX12Bus  # noqa: E402
from hw_helpers import small_gait  # noqa: E402

from evogait.cli import cli  # noqa: E402
from evogait.gait import save_gait  # noqa: E402
from evogait.recording import load_recording  # noqa: E402

SAMPLES = {
    "18": ",".join(map(str, range(1, 19))),
    "12": ",".join(map(str, range(7, 19))),
    "1": "13",
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--cycles", type=int, default=8)
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp())
    gait = save_gait(small_gait(), folder / "gait.json")
    for label, ids in SAMPLES.items():
        out = folder / f"rec{label}.json"
        with AX12Bus(folder, tau_s=0.03) as emu:
            result = CliRunner().invoke(cli, [
                "record", str(gait), "--port", str(emu.path), "--out", str(out),
                "--cycles", str(args.cycles), "--sample", ids, "--latency-ms", "16"])  # fmt: skip
        assert result.exit_code == 0, result.output
        rec = load_recording(out)
        per_read = np.diff(rec.sample_t_s.ravel())
        late = result.output.split("latest step ")[1].split(" ms")[0]
        gap_ms = 1e3 * np.median(per_read)
        print(
            f"{label:>2} servo(s): {rec.sample_rate_hz:7.1f} full samples/s, "
            f"{rec.sample_t_s.shape[0]} samples in {rec.duration_s:.2f} s, median gap "
            f"between reads {gap_ms:.3f} ms, latest row {late} ms"
        )
    with AX12Bus(folder, tau_s=0.03) as emu:
        result = CliRunner().invoke(cli, [
            "play", str(gait), "--port", str(emu.path), "--cycles", str(args.cycles),
            "--latency-ms", "16"])  # fmt: skip
    print("play (no reads): latest row", result.output.split("latest step ")[1].strip())


if __name__ == "__main__":
    main()
