"""Where `lerobot-door-benchmark` runs its jobs: here (`LocalLauncher`, the default, `--local_jobs` at a
time), or as Slurm jobs through submitit (`SubmititLauncher`, `--launcher=slurm`).

Both start a job once the jobs it needs (`Job.after`) are done and build its command only then (a training
that resumes, or the checkpoint an evaluation loads, depends on what is on disk at that moment); both
reuse the same finished results and write the logs, `commands.jsonl` and every result into the same
results folder, so a run can be started on one and resumed on the other. Independent jobs (the trainings
of the seeds, the evaluations) run side by side.
"""

import logging
import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from tqdm import tqdm

from lerobot_objectcentric.benchmark.jobs import (
    Job,
    last_progress_line,
    log_file,
    ran_record,
    reused_record,
    run_logged,
    time_left,
)

LAUNCHERS = ("local", "slurm")


@dataclass
class SlurmConfig:
    """Resources of each Slurm job of `--launcher=slurm` (one per record, training, evaluation, timing).

    Args:
        partition: Slurm partition; None = the cluster's default.
        gpus_per_job: GPUs of an evaluation or timing job; a training gets `--train_gpus`, recording none;
            no job asks for GPUs when the benchmark's device is the CPU.
        cpus_per_job: CPUs per job (data-loader workers, simulated environments).
        time_min: Time limit per job [min]; an interrupted training resumes when the benchmark is rerun.
        poll_s: Seconds between checks of the submitted jobs.
    """

    partition: str | None = None
    gpus_per_job: int = 1
    cpus_per_job: int = 8
    time_min: int = 240
    poll_s: float = 30.0


class Launcher(Protocol):
    def run(self, jobs: list[Job], output_dir: Path, env: dict[str, str]) -> list[dict]:
        """Run the jobs whose results are missing, each after the jobs it needs.

        Args:
            jobs: In an order in which every job comes after the jobs it needs.
            output_dir: The results folder (logs, `commands.jsonl`).
            env: Environment variables to set for every command (on top of the environment it runs in).

        Returns:
            One record per job, in the order of `jobs` (`jobs.ran_record` / `reused_record`).
        """
        ...


class Started(Protocol):
    """A job handed to a launcher: a `concurrent.futures.Future` or a `submitit.Job`."""

    def done(self) -> bool: ...

    def result(self) -> float: ...


def _may_start(job: Job, running: list[Job], max_running: int | None) -> bool:
    """On this machine (`max_running` set): a free slot, and no job that must run alone on either side. On a
    cluster (None) every job has its own resources."""
    if max_running is None or not running:
        return True
    if job.alone or any(other.alone for other in running):
        return False
    return len(running) < max_running


def run_when_ready(
    jobs: list[Job],
    output_dir: Path,
    start: Callable[[Job, list[str], Path], Started],
    max_running: int | None,
    poll_s: float,
) -> list[dict]:
    """Start every job whose needed jobs are done, in the order of `jobs`, at most `max_running` at a time
    (None: no limit, a cluster), a job marked `alone` with none beside it (here), reusing finished results;
    show the progress; return one record per job.

    After a failure no new job starts; the running ones finish (their results stay valid), then the
    first failure is raised, as `make -j` does.
    """
    records: dict[str, dict] = {}
    running: dict[str, tuple[Job, Started, list[str], Path]] = {}
    pending, finished, failures = list(jobs), [], []
    eta = "time left: known after the first job"
    # tqdm's own estimate assumes jobs of equal length; `time_left` averages per kind of job instead.
    bar = "{desc} {n_fmt}/{total_fmt} jobs [{elapsed} elapsed]{postfix}"
    progress = tqdm(total=len(jobs), desc="benchmark", bar_format=bar, dynamic_ncols=True)
    try:
        while (pending and not failures) or running:
            started = True
            while started and not failures:  # reusing a result can make further jobs ready
                started = False
                for job in [j for j in pending if all(name in records for name in j.after)]:
                    if job.done():
                        tqdm.write(f"reuse {job.name}")
                        pending.remove(job)
                        records[job.name] = reused_record(job)
                        progress.update()
                        started = True
                    elif _may_start(job, [j for j, *_ in running.values()], max_running):
                        pending.remove(job)
                        command, log_path = job.command(), log_file(output_dir, job)
                        tqdm.write(f"run {job.name}: {' '.join(command)}")
                        running[job.name] = (job, start(job, command, log_path), command, log_path)
                        started = True
            if not running:
                if pending and not failures:
                    missing = sorted({name for job in pending for name in job.after} - set(records))
                    raise ValueError(f"jobs wait for jobs that are not planned: {missing}")
                break
            time.sleep(poll_s)
            newly_done = 0
            for name in [name for name, (_, handle, _, _) in running.items() if handle.done()]:
                job, handle, command, log_path = running.pop(name)
                try:
                    job.duration_s = handle.result()
                except Exception as error:
                    job_id = getattr(handle, "job_id", None)
                    where = f" (job {job_id})" if job_id else ""
                    failures.append((RuntimeError(f"{job.name} failed{where}; log {log_path}"), error))
                    tqdm.write(f"FAILED {job.name}; log {log_path}")
                    continue
                tqdm.write(f"done {job.name} in {job.duration_s:.0f} s")
                records[name] = ran_record(job, command, log_path, output_dir)
                finished.append(job)
                newly_done += 1
                waiting = [j for j in pending if not j.done()] + [j for j, *_ in running.values()]
                eta = time_left(waiting, finished, max_running)
            # The count, the jobs' names and the estimate change together: one refresh shows all three.
            progress.set_description(", ".join(running) or "benchmark", refresh=False)
            newest = [last_progress_line(log_path) for *_, log_path in running.values()]
            progress.set_postfix_str(" | ".join([eta, *filter(None, newest)]), refresh=False)
            progress.update(newly_done)
            progress.refresh()
    finally:
        progress.close()
    if failures:
        failure, cause = failures[0]
        raise failure from cause
    return [records[job.name] for job in jobs]


class LocalLauncher:
    """Runs the jobs on this machine, `max_jobs` at a time (each job's command in a subprocess)."""

    def __init__(self, max_jobs: int = 1, poll_s: float = 2.0):
        if max_jobs < 1:
            raise ValueError(f"local_jobs must be >= 1, got {max_jobs}")
        self.max_jobs = max_jobs
        self.poll_s = poll_s

    def run(self, jobs: list[Job], output_dir: Path, env: dict[str, str]) -> list[dict]:
        env = {**os.environ, **env}
        with ThreadPoolExecutor(self.max_jobs) as pool:

            def start(job: Job, command: list[str], log_path: Path) -> Started:
                return pool.submit(run_logged, job.name, command, log_path, env)

            return run_when_ready(jobs, output_dir, start, self.max_jobs, self.poll_s)


def run_command(name: str, command: list[str], log_path: Path, env: dict[str, str]) -> float:
    """`jobs.run_logged` inside a submitit job, in that job's environment plus `env`."""
    return run_logged(name, command, log_path, {**os.environ, **env})


class SubmititLauncher:
    """Runs every job as a submitit job: on Slurm (`cluster="slurm"`), or as local processes
    (`cluster="local"`, submitit's local executor, for tests).

    Args:
        slurm: Resources per job.
        train_gpus: GPUs of a training job (see `jobs.train_launch`).
        use_gpus: False when the benchmark runs on the CPU: no job asks for GPUs.
        cluster: submitit cluster, "slurm" or "local".
    """

    def __init__(self, slurm: SlurmConfig, train_gpus: int, use_gpus: bool, cluster: str = "slurm"):
        self.slurm = slurm
        self.train_gpus = train_gpus
        self.use_gpus = use_gpus
        self.cluster = cluster

    def _resources(self, job: Job) -> dict:
        gpus = {"record": 0, "train": self.train_gpus}.get(job.kind, self.slurm.gpus_per_job)
        resources = {
            "name": job.name.replace(" ", "_"),
            "timeout_min": self.slurm.time_min,
            "cpus_per_task": self.slurm.cpus_per_job,
            "nodes": 1,
            "tasks_per_node": 1,  # a multi-GPU training starts its processes itself (accelerate)
        }
        if gpus > 0 and self.use_gpus:  # no `--gpus-per-node=0`: GPU-less partitions may refuse it
            resources["gpus_per_node"] = gpus
        if self.slurm.partition is not None:
            resources["slurm_partition"] = self.slurm.partition
        return resources

    def run(self, jobs: list[Job], output_dir: Path, env: dict[str, str]) -> list[dict]:
        import submitit  # the optional extra `[slurm]`

        def start(job: Job, command: list[str], log_path: Path) -> Started:
            # One executor per job: parameters set for one job must not carry over to the next.
            executor = submitit.AutoExecutor(output_dir / "logs" / "submitit", cluster=self.cluster)
            executor.update_parameters(**self._resources(job))
            submitted = executor.submit(run_command, job.name, command, log_path, env)
            logging.info("submitted %s as job %s", job.name, submitted.job_id)
            return submitted

        return run_when_ready(jobs, output_dir, start, None, self.slurm.poll_s)


def make_launcher(
    name: str, slurm: SlurmConfig, train_gpus: int, use_gpus: bool, local_jobs: int = 1
) -> LocalLauncher | SubmititLauncher:
    """The launcher of `--launcher=<name>` (`local_jobs`: jobs the local one runs at a time)."""
    if name == "local":
        return LocalLauncher(local_jobs)
    if name == "slurm":
        return SubmititLauncher(slurm, train_gpus, use_gpus)
    raise ValueError(f"launcher must be one of {LAUNCHERS}, got {name!r}")
