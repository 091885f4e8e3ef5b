"""`--executor ray`: one Ray task per video, on an embedded Ray on this machine or on a Ray cluster.

Ray schedules, retries and recycles: each video is one task (render_task) asking for --cpus-per-video CPUs
(and --gpus-per-video GPUs for cuda_ad_rgb); a worker process serves at most --max-calls videos before Ray
replaces it (Mitsuba leaks a little memory per scene load, mitsuba3 #1890); a task whose worker died (killed,
out of memory, node lost) is retried up to --max-retries times, from scratch in a fresh .partial folder
(atomic_folder removes the dead attempt's leftovers); a task that raised (a bug, bad input) is not retried.

Every worker writes into --out itself, so --out must be one folder that every node mounts at the same path:
check_output proves it, per node, before anything is rendered.

Ray is imported only here and only when this executor is made: `import_ray`.
"""

from __future__ import annotations

import logging
import os
import resource
import socket
import uuid
from dataclasses import replace
from pathlib import Path

from synthsurg.errors import InputError
from synthsurg.executors import PROBE_PREFIX, Executor, Progress, VideoTask, one_line

DEFAULT_MAX_CALLS = 8  # videos per worker process before Ray starts a fresh one (0: never)
DEFAULT_MAX_RETRIES = 3  # retries of a video whose worker died
OBJECT_STORE_BYTES = 256 << 20  # the embedded Ray's: tasks pass a spec in and a small dict out


def import_ray():
    try:
        import ray
    except ModuleNotFoundError as e:
        if e.name not in ("ray", None):
            raise
        raise InputError("--executor ray needs Ray: pip install 'synthsurg[ray]'") from None
    return ray


def _assigned_cpus(default: int) -> int:
    import ray

    try:
        cpus = ray.get_runtime_context().get_assigned_resources().get("CPU", default)
    except Exception:  # not inside a Ray task (called directly, e.g. in a test)
        cpus = default
    return max(1, int(cpus))


def _limit_threads(threads: int, variant: str) -> None:
    """Render with `threads` CPU threads (drjit's pool, OpenCV's), so that the videos running side by side
    on a node use its cores without oversubscribing them."""
    import cv2 as cv

    from synthsurg.render.mitsuba_env import import_mitsuba

    import_mitsuba(variant)  # finds libLLVM before drjit's first import
    import drjit

    drjit.set_thread_count(threads)
    cv.setNumThreads(threads)


def render_task(task: VideoTask, threads: int) -> dict:
    """The Ray task of one video: render it unless it is there already (a retry whose earlier attempt
    finished but whose result was lost). What it did, and this worker's pid, host and peak RSS."""
    final = Path(task.folder)
    rendered = False
    if not final.is_dir():
        _limit_threads(_assigned_cpus(threads), task.outputs.variant)
        try:
            task.render()
            rendered = True
        except Exception:
            if not final.is_dir():  # else an earlier attempt of this video, still alive, finished it meanwhile
                raise
    return {"label": task.label, "frames": task.n_frames, "rendered": rendered, "pid": os.getpid(),
            "host": socket.gethostname(), "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}


def probe_task(folder: str, driver_name: str, token: str, own_name: str) -> dict:
    """Runs on one node: does it see the driver's probe file in `folder`, and can it write its own there."""
    here = {"host": socket.gethostname(), "error": None}
    try:
        seen = (Path(folder) / driver_name).read_text() == token
    except OSError as e:
        seen = False
        here["error"] = one_line(e)
    if not seen:
        here["error"] = here["error"] or f"{driver_name} there does not hold the driver's token"
        return here
    try:
        (Path(folder) / own_name).write_text(token)
    except OSError as e:
        here["error"] = one_line(e)
    return here


def unprobe_task(folder: str, own_name: str) -> None:
    (Path(folder) / own_name).unlink(missing_ok=True)


def remove_stale_probes(out: Path) -> None:
    """Probe files left by a driver that was killed mid-check (the caller holds the output lock)."""
    for p in Path(out).glob(PROBE_PREFIX + "*"):
        p.unlink(missing_ok=True)


class RayExecutor(Executor):
    """One Ray task per video. address: None starts an embedded Ray on this machine (ray.init(address=
    "local")), else joins a cluster ("auto", "HOST:PORT" or "ray://HOST:10001"); if this process is already
    connected to Ray (ray.init called before), that connection is used and left open at the end."""

    name = "ray"

    def __init__(self, address: str | None = None, cpus_per_video: int | None = None,
                 gpus_per_video: float | None = None, max_calls: int | None = None, max_retries: int | None = None):
        self.ray = import_ray()
        for flag, value in (("--cpus-per-video", cpus_per_video), ("--max-calls", max_calls),
                            ("--max-retries", max_retries)):
            if value is not None and (value < 0 or (value == 0 and flag == "--cpus-per-video")):
                raise InputError(f"{flag} must be {'at least 1' if flag == '--cpus-per-video' else '0 or more'}, "
                                 f"got {value}")
        if gpus_per_video is not None and not gpus_per_video >= 0:
            raise InputError(f"--gpus-per-video must be 0 or more, got {gpus_per_video}")
        self.address = address
        self.cpus_requested, self.gpus_requested = cpus_per_video, gpus_per_video
        self.max_calls = DEFAULT_MAX_CALLS if max_calls is None else max_calls
        self.max_retries = DEFAULT_MAX_RETRIES if max_retries is None else max_retries
        self.owned = False  # this executor started the Ray it uses (and shuts it down)
        self.cpus = self.gpus = 0
        self.variant = "auto"
        self.nodes: list[dict] = []  # the alive nodes a video fits on
        self.results: list[dict] = []  # what each finished task returned, in the order they finished

    # --- start: connect, choose the resources of a video ---
    def start(self, variant: str) -> None:
        ray = self.ray
        if not ray.is_initialized():
            if self.address is not None:
                self._check_reachable(self.address)
            quiet = dict(log_to_driver=False, logging_level=logging.ERROR)
            try:
                if self.address is None:
                    ray.init(address="local", include_dashboard=False, object_store_memory=OBJECT_STORE_BYTES,
                             **quiet)
                else:
                    ray.init(address=self.address, **quiet)
            except (ConnectionError, ValueError, RuntimeError) as e:
                where = "start an embedded Ray" if self.address is None else f"join the Ray cluster at {self.address}"
                raise InputError(f"could not {where}: {one_line(e)}") from None
            self.owned = True
        self._choose_resources(variant)

    @staticmethod
    def _check_reachable(address: str) -> None:
        """A HOST:PORT (or ray://HOST:PORT) nobody listens at: one line now (Ray itself would retry for ever)."""
        host, _, port = address.removeprefix("ray://").rpartition(":")
        if not (host and port.isdigit()):
            return  # auto, or a form Ray resolves itself
        try:
            socket.create_connection((host.strip("[]"), int(port)), timeout=10).close()
        except OSError as e:
            raise InputError(f"could not join the Ray cluster at {address}: {one_line(e)}") from None

    def _choose_resources(self, variant: str) -> None:
        alive = [n for n in self.ray.nodes() if n.get("Alive")]
        cpus_of = lambda n: float(n.get("Resources", {}).get("CPU", 0))  # noqa: E731
        gpus_of = lambda n: float(n.get("Resources", {}).get("GPU", 0))  # noqa: E731
        has_gpus = any(gpus_of(n) > 0 for n in alive)
        if variant == "auto":
            want_gpu = self.gpus_requested > 0 if self.gpus_requested is not None else has_gpus
            variant = "cuda_ad_rgb" if want_gpu else "llvm_ad_rgb"
        gpus = self.gpus_requested if self.gpus_requested is not None else (1.0 if variant.startswith("cuda") else 0.0)
        if variant.startswith("cuda") and gpus <= 0:
            raise InputError(f"--variant {variant} renders on a GPU: --gpus-per-video must be more than 0")
        if gpus > 0 and not variant.startswith("cuda"):
            raise InputError(f"--gpus-per-video {gpus:g}: --variant {variant} renders on the CPU")
        if gpus > 0 and not has_gpus:
            raise InputError(f"--variant {variant}: the Ray cluster has no GPU")
        if self.cpus_requested is not None:
            cpus = self.cpus_requested
        else:  # a whole node (the smallest) per video; with GPUs, its share of the node's cores
            sizes = [cpus_of(n) * (min(1.0, gpus / gpus_of(n)) if gpus else 1.0) for n in alive
                     if cpus_of(n) > 0 and gpus_of(n) >= gpus]
            cpus = max(1, int(min(sizes, default=1)))
        self.nodes = [n for n in alive if cpus_of(n) >= cpus and gpus_of(n) >= gpus]
        if not self.nodes:
            biggest = max(alive, key=cpus_of, default=None)
            largest = f"{cpus_of(biggest):g} CPUs, {gpus_of(biggest):g} GPUs" if biggest else "none alive"
            raise InputError(f"no node of the Ray cluster has {cpus} CPUs and {gpus:g} GPUs for a video (largest: "
                             f"{largest}); choose a smaller --cpus-per-video or --gpus-per-video")
        self.cpus, self.gpus, self.variant = cpus, gpus, variant

    @property
    def remote_options(self) -> dict:
        """The options of a video's task: a worker death is retried, a raised exception is not."""
        return dict(num_cpus=self.cpus, num_gpus=self.gpus, max_calls=self.max_calls, max_retries=self.max_retries,
                    retry_exceptions=False)

    def stop(self) -> None:
        if self.owned and self.ray.is_initialized():
            self.ray.shutdown()
        self.owned = False

    # --- --out must be shared ---
    def worker_path(self, out: Path) -> str:
        """`out` as the workers are told it (absolute, symlinks kept: a shared mount may differ in its real path)."""
        return os.path.abspath(out)

    def check_output(self, out: Path) -> None:
        """Every node that may render a video sees the driver's files in --out and writes files the driver
        sees there; else an InputError. The probe files are removed again."""
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

        ray = self.ray
        remove_stale_probes(out)
        folder = self.worker_path(out)
        key = uuid.uuid4().hex
        driver_name, token = f"{PROBE_PREFIX}{key}", uuid.uuid4().hex
        mine = Path(out) / driver_name
        mine.write_text(token)
        probe, unprobe = (ray.remote(num_cpus=0, max_retries=1)(f) for f in (probe_task, unprobe_task))
        names = {n["NodeID"]: f"{PROBE_PREFIX}{key}.{i}" for i, n in enumerate(self.nodes)}
        on = {node: dict(scheduling_strategy=NodeAffinitySchedulingStrategy(node, soft=False)) for node in names}
        try:
            results = ray.get([probe.options(**on[node]).remote(folder, driver_name, token, name)
                               for node, name in names.items()])
            for (node, name), result in zip(names.items(), results):
                theirs = Path(out) / name
                where = f"a Ray worker on {result['host']} (node {node[:8]})"
                if result["error"]:
                    problem = f"{where} cannot use it ({result['error']})"
                elif not (theirs.is_file() and theirs.read_text() == token):
                    problem = f"a file that {where} wrote into it is not here"
                else:
                    continue
                raise InputError(f"--out {folder} is not shared with the Ray workers: {problem}; give a folder that "
                                 "every node of the cluster mounts at the same path")
        finally:
            mine.unlink(missing_ok=True)
            try:
                ray.get([unprobe.options(**on[node]).remote(folder, name) for node, name in names.items()])
            except self.ray.exceptions.RayError:
                pass
            for name in names.values():
                (Path(out) / name).unlink(missing_ok=True)

    # --- the videos ---
    def run(self, tasks: list[VideoTask], progress: Progress) -> None:
        ray = self.ray
        remote = ray.remote(**self.remote_options)(render_task)
        refs = {remote.remote(replace(t, outputs=replace(t.outputs, variant=self.variant)), self.cpus): t for t in tasks}
        progress.current = f"{len(refs)} tasks on {len(self.nodes)} node{'s' * (len(self.nodes) != 1)}"
        progress.frames(0)
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    task = refs[ref]
                    try:
                        result = ray.get(ref)
                    except ray.exceptions.RayError as e:
                        progress.failed(task, self._message(e))
                    else:
                        self.results.append(result)
                        progress.finished(task, result["frames"])
        finally:
            for ref in pending:  # interrupted: stop what still runs (an embedded Ray stops with its driver anyway)
                try:
                    ray.cancel(ref, force=True)
                except Exception:
                    pass

    def _message(self, e: Exception) -> str:
        exceptions = self.ray.exceptions
        if isinstance(e, exceptions.RayTaskError):
            cause = getattr(e, "cause", None)
            return one_line(cause) if isinstance(cause, BaseException) else one_line(e)
        tries = f" (given up after {self.max_retries} retr{'y' if self.max_retries == 1 else 'ies'})"
        return one_line(e) + tries
