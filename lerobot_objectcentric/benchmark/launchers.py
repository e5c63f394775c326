"""Where `lerobot-door-benchmark` runs its jobs: here, one after the other (`LocalLauncher`, the default), or
as Slurm jobs through submitit (`SubmititLauncher`, `--launcher=slurm`).

Both run the same commands (`jobs.Job`), reuse the same finished results, and write the logs,
`commands.jsonl` and every result into the same results folder, so a run can be started on one and resumed
on the other. The submitit launcher submits a job once the jobs it needs (`Job.after`) are done and builds
its command only then: a training that resumes, or the checkpoint an evaluation loads, depends on what is
on disk at that moment. Independent jobs (the trainings of the seeds, the evaluations) run in parallel.
"""

import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from lerobot_objectcentric.benchmark.jobs import (
    Job,
    log_file,
    ran_record,
    reused_record,
    run_jobs,
    run_logged,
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


class LocalLauncher:
    """Runs the jobs here, one after the other, with a progress bar (`jobs.run_jobs`)."""

    def run(self, jobs: list[Job], output_dir: Path, env: dict[str, str]) -> list[dict]:
        return run_jobs(jobs, output_dir, {**os.environ, **env})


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

        records: dict[str, dict] = {}
        running: dict[str, tuple[Job, submitit.Job, list[str], Path]] = {}
        pending = list(jobs)
        while pending or running:
            # Reusing a result can make further jobs ready: start jobs until none is.
            while ready := [j for j in pending if all(name in records for name in j.after)]:
                for job in ready:
                    pending.remove(job)
                    if job.done():
                        logging.info("reuse %s", job.name)
                        records[job.name] = reused_record(job)
                        continue
                    command, log_path = job.command(), log_file(output_dir, job)
                    # One executor per job: parameters set for one job must not carry over to the next.
                    executor = submitit.AutoExecutor(output_dir / "logs" / "submitit", cluster=self.cluster)
                    executor.update_parameters(**self._resources(job))
                    submitted = executor.submit(run_command, job.name, command, log_path, env)
                    logging.info("submitted %s as job %s: %s", job.name, submitted.job_id, " ".join(command))
                    running[job.name] = (job, submitted, command, log_path)
            if not running:
                if pending:
                    missing = sorted({name for job in pending for name in job.after} - set(records))
                    raise ValueError(f"jobs wait for jobs that are not planned: {missing}")
                break
            time.sleep(self.slurm.poll_s)
            for name in [name for name, (_, submitted, _, _) in running.items() if submitted.done()]:
                job, submitted, command, log_path = running.pop(name)
                try:
                    job.duration_s = submitted.result()
                except Exception as error:
                    raise RuntimeError(
                        f"{job.name} failed (job {submitted.job_id}); log {log_path}"
                    ) from error
                logging.info("done %s in %.0f s", job.name, job.duration_s)
                records[name] = ran_record(job, command, log_path, output_dir)
        return [records[job.name] for job in jobs]


def make_launcher(
    name: str, slurm: SlurmConfig, train_gpus: int, use_gpus: bool
) -> LocalLauncher | SubmititLauncher:
    """The launcher of `--launcher=<name>`."""
    if name == "local":
        return LocalLauncher()
    if name == "slurm":
        return SubmititLauncher(slurm, train_gpus, use_gpus)
    raise ValueError(f"launcher must be one of {LAUNCHERS}, got {name!r}")
