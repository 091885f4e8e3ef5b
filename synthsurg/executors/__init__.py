"""How the videos of a dataset get rendered: one task per video, each stages.render_video (a pure function
of its arguments that writes one video folder atomically), so executors add no state and a video is
rendered the same wherever it runs.

  local  one video after another in this process (the default)
  ray    one Ray task per video, on this machine or a Ray cluster (synthsurg.executors.ray_executor)

An executor renders the videos it is given, reports each as done or failed (with a one-line message) to a
Progress, and goes on after a failure; the driver (synthsurg.pipeline) decides what a failure means for the
dataset. The driver holds OUT/.synthsurg.lock (synthsurg.executors.lock) while it runs.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from synthsurg.errors import InputError
from synthsurg.executors.lock import LOCK_NAME
from synthsurg.executors.memory import release_freed_memory
from synthsurg.outputs import VideoOutputs
from synthsurg.spec import SceneSpec

PROBE_PREFIX = ".synthsurg.probe."  # shared-folder probes (ray_executor.RayExecutor.check_output)


def is_driver_file(name: str) -> bool:
    """A file a driver keeps at the top of OUT while it runs (its lock, a probe): not part of the dataset."""
    return name.startswith(LOCK_NAME) or name.startswith(PROBE_PREFIX)


@dataclass(frozen=True)
class VideoTask:
    """One video: everything render_video needs, in a form that pickles across machines."""

    label: str  # case_1/2
    video_id: str  # case_1_2
    folder: str  # the video's final folder, an absolute path as every worker sees it
    spec: SceneSpec
    seed: int
    index: int
    outputs: VideoOutputs

    @property
    def n_frames(self) -> int:
        return self.spec.video.n_frames

    def render(self, on_frames: Callable[[int], None] = lambda n: None) -> None:
        from synthsurg import stages

        try:
            stages.render_video(self.spec, self.seed, self.index, Path(self.folder), self.video_id, self.outputs,
                                on_frames=on_frames)
        finally:  # what the video freed (hundreds of MB) goes back to the system
            release_freed_memory()


def one_line(e: BaseException) -> str:
    """An exception as one line: an InputError's message; otherwise its type and the first line of its message."""
    text = next((line.strip() for line in str(e).splitlines() if line.strip()), "")
    if isinstance(e, InputError):
        return text or type(e).__name__
    return f"{type(e).__name__}: {text}" if text else type(e).__name__


class Progress:
    """The driver's view of a run: one bar over the frames of every video to do, the videos done and failed
    in its postfix; a failure is written as it happens (`error: case_C/V: message`, also with the bar off)."""

    def __init__(self, total_frames: int, desc: str, enabled: bool = True):
        from tqdm import tqdm

        self._tqdm = tqdm
        self.bar = tqdm(total=total_frames, unit="frame", disable=not enabled, file=sys.stderr, desc=desc)
        self.done: list[VideoTask] = []
        self.failures: list[tuple[VideoTask, str]] = []
        self.current = ""

    def _postfix(self) -> None:
        counts = f"{len(self.done)} done, {len(self.failures)} failed"
        self.bar.set_postfix_str(f"{self.current} | {counts}" if self.current else counts)

    def frames(self, n: int) -> None:
        self.bar.update(n)

    def started(self, task: VideoTask) -> None:
        self.current = f"{task.label} {task.spec.name}"
        self._postfix()

    def finished(self, task: VideoTask, frames: int = 0) -> None:
        self.done.append(task)
        if frames:
            self.bar.update(frames)
        self._postfix()

    def failed(self, task: VideoTask, message: str) -> None:
        self.failures.append((task, message))
        self._tqdm.write(f"error: {task.label}: {message}", file=sys.stderr)
        self._postfix()

    def close(self) -> None:
        self.bar.close()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Executor:
    """Runs VideoTasks. start() before the first run (it may refuse with an InputError), stop() at the end."""

    name = "base"

    def start(self, variant: str) -> None:
        """Get ready to render with Mitsuba `variant` (auto or a variant name)."""

    def check_output(self, out: Path) -> None:
        """Refuse (InputError) an output folder the renderers cannot write to or the driver cannot read back."""

    def run(self, tasks: list[VideoTask], progress: Progress) -> None:
        raise NotImplementedError

    def stop(self) -> None:
        """Release what start() took (also after an error)."""


class LocalExecutor(Executor):
    """One video after another, in this process, progress per frame."""

    name = "local"

    def run(self, tasks: list[VideoTask], progress: Progress) -> None:
        for task in tasks:
            progress.started(task)
            try:
                task.render(on_frames=progress.frames)
            except Exception as e:  # a bug or bad input in this video: report it and go on with the others
                progress.failed(task, one_line(e))
            else:
                progress.finished(task)
