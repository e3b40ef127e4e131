"""TensorBoard events of a run (``[logging] tensorboard``): its rows and stage bests.

``RUN/tensorboard/`` holds TFRecord event files written with tensorboardX (no TensorFlow,
no torch). Every number of each ``metrics.jsonl`` row is a scalar whose tag is the row's
key (``best_fitness``, ``mean_fitness``, ``num_fell``, ``diversity_ticks``,
``evals_per_s``, ``qd_score`` of a repertoire run, ...), at ``global_step`` = the run's
generation index counted over all stages (stage 1's generations first); a row is one
event (one record), so it is written whole or not at all. At each stage's
end its best gait's figure (``viz.plots.plot_gaits``) is an image tagged
``stage_best/stage<k>`` at the stage's last step. Scalars are float32 (the event format's
``simple_value``); ``metrics.jsonl`` stays the reference at full precision.

The events follow the log, never lead it: a generation's events are written after its
``metrics.jsonl`` row. Opening the writer reads back which steps the event files hold and
writes the log's rows (and the stage bests' figures) they lack, so a run killed between
its log and its events, or resumed with logging newly switched on, ends with each step
written once. A record cut short by a kill ends that file's reading there (TensorBoard
reads it the same way); its step is written again in the session's new file.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

DIR = "tensorboard"
"""The event files' folder inside the run directory."""
ROW_TAG = "stage"
"""The scalar every row has: the steps holding it are the rows written."""
MAX_QUEUE = 64
"""Length of tensorboardX's queue of events (its thread writes them; closing drains it)."""
FIGURE_TAG = "stage_best/stage{}"
"""The image tag of stage k's best gait (k from 1)."""
_SKIP = frozenset({"generation"})  # the step says it
MAX_EVENT_FILE_BYTES = 1 << 30
"""Largest event file read back (a run's rows and figures are about 0.1 MB a stage)."""


def _masked_crc(data: bytes) -> int:
    from tensorboardX.crc32c import crc32c

    crc = crc32c(data)
    return (((crc >> 15) | (crc << 17)) + 0xA282EAD8) & 0xFFFFFFFF


def read_records(path: Path) -> Iterator[bytes]:
    """The intact TFRecords of one event file, up to the first cut short or damaged.

    Only a regular file is read (a FIFO or device under the name is passed over, as a
    file of no records); one over ``MAX_EVENT_FILE_BYTES`` is refused in one line
    (``RunDirError``): run directories may come from someone else."""
    import stat

    from evogait.evolve.rundir import RunDirError

    info = Path(path).stat()
    if not stat.S_ISREG(info.st_mode):
        return
    if info.st_size > MAX_EVENT_FILE_BYTES:
        raise RunDirError(f"{path}: event file of {info.st_size} bytes, over the "
                          f"{MAX_EVENT_FILE_BYTES} this reads back")  # fmt: skip
    from evogait.userfile import read_bytes

    try:  # the one bounded reader: closes the race of a file swapped since the stat
        raw = read_bytes(path, "event file", MAX_EVENT_FILE_BYTES, RunDirError)
    except RunDirError:
        return  # passed over, as a file of no records
    at = 0
    while at + 12 <= len(raw):
        header = raw[at : at + 8]
        (length,) = struct.unpack("<Q", header)
        if struct.unpack("<I", raw[at + 8 : at + 12])[0] != _masked_crc(header):
            return
        end = at + 12 + length
        if end + 4 > len(raw):
            return
        data = raw[at + 12 : end]
        if struct.unpack("<I", raw[end : end + 4])[0] != _masked_crc(data):
            return
        yield data
        at = end + 4


def read_events(run_dir: Path) -> list:
    """Every intact event (``tensorboardX.proto.event_pb2.Event``) of a run's event
    files, file by file in name order."""
    from google.protobuf.message import DecodeError
    from tensorboardX.proto.event_pb2 import Event

    events = []
    for path in event_files(run_dir):
        for data in read_records(path):
            try:
                events.append(Event.FromString(data))
            except DecodeError:  # a record whose CRC holds but whose bytes are no event
                break
    return events


def event_files(run_dir: Path) -> list[Path]:
    """The run's event files, in name order."""
    folder = Path(run_dir) / DIR
    return sorted(folder.glob("events.out.tfevents.*")) if folder.is_dir() else []


def written(run_dir: Path) -> tuple[set[int], set[str]]:
    """(steps whose row is written, image tags written) of a run's event files."""
    steps, images = set(), set()
    for event in read_events(run_dir):
        for value in event.summary.value:
            if value.tag == ROW_TAG:
                steps.add(int(event.step))
            elif value.HasField("image"):
                images.add(value.tag)
    return steps, images


def scalars(row: dict) -> dict[str, float]:
    """The numbers of a log row that become scalars (booleans as 0/1; None and text
    left out)."""
    out = {}
    for key, value in row.items():
        if key in _SKIP or value is None or isinstance(value, str):
            continue
        if isinstance(value, bool | int | float):
            out[key] = float(value)
    return out


class TensorBoardLog:
    """The run's event writer (``tensorboardX.FileWriter``): one new event file per
    session, appended to as the run goes.

    Args:
      run_dir: the run directory (its ``tensorboard/`` folder is made if missing).
      stage_generations: each stage's generations (the steps' offsets).
    """

    def __init__(self, run_dir: Path, stage_generations: Sequence[int]) -> None:
        from tensorboardX import FileWriter

        self.run_dir = Path(run_dir)
        self._offsets = np.concatenate([[0], np.cumsum(stage_generations)]).astype(int)
        self._steps, self._images = written(self.run_dir)
        folder = self.run_dir / DIR
        # Sessions in one second on one host would share tensorboardX's file name.
        suffix = f".s{len(event_files(self.run_dir))}"
        self._writer = FileWriter(str(folder), MAX_QUEUE, flush_secs=10, filename_suffix=suffix)

    def step(self, row: dict) -> int:
        """A row's global step: its generation counted over all stages."""
        return int(self._offsets[row["stage"] - 1]) + int(row["generation"])

    def rows(self, rows: Sequence[dict]) -> None:
        """Write the rows not written yet (one event each) and flush."""
        from tensorboardX.proto.summary_pb2 import Summary
        from tensorboardX.summary import scalar

        for row in rows:
            step = self.step(row)
            if step in self._steps:
                continue
            values = [scalar(tag, value).value[0] for tag, value in scalars(row).items()]
            self._writer.add_summary(Summary(value=values), step)
            self._steps.add(step)
        self._writer.flush()

    def stage_bests(self, docs: Sequence[dict]) -> None:
        """Write the figure of each stage best (gait documents, stage 1 first) not
        written yet, at its stage's last step, and flush."""
        from tensorboardX import summary

        for k, doc in enumerate(docs, start=1):
            tag = FIGURE_TAG.format(k)
            if tag in self._images:
                continue
            image = summary.image(tag, _gait_image(doc, k), dataformats="HWC")
            self._writer.add_summary(image, int(self._offsets[k]) - 1)
            self._images.add(tag)
        self._writer.flush()

    def close(self) -> None:
        self._writer.close()


def _gait_image(doc: dict, stage: int) -> np.ndarray:
    """The best gait's figure as an RGB array (height, width, 3) of uint8."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from evogait.gait.file import gait_from_dict
    from evogait.viz.plots import plot_gaits

    meta = doc.get("meta", {})
    title = f"stage {stage} best ({meta.get('mass_kg', 0):.2f} kg, gen {meta.get('generation')})"
    fig = plot_gaits([(title, gait_from_dict(doc, f"stage {stage} best"))])
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()


__all__ = ["DIR", "TensorBoardLog", "read_events", "read_records", "scalars", "written"]
