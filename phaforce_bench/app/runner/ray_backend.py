"""`run --backend ray`: the same job graph on a Ray cluster, each job one Ray task.

What stays the local backend's: the plan, the skip-done rule, the order in which jobs become ready, what a failure
does to the jobs that need it, the ETA and run.json all come from the one scheduler (scheduler.run_jobs); only its
`launch` differs. A job is submitted, once everything it needs has finished, as a Ray task that asks for its slots as
CPUs (`num_cpus`; a collection's episode workers count), a training of a GPU profile also for a GPU (`num_gpus`,
where the cluster has any: `train --device auto` then finds it), and runs the job's command in a subprocess, as the local
launcher does, with one torch thread. The runner polls each task with `ray.wait` and ends the tasks it started when
it stops.

The cluster must share the results folder with this process at the same path (a shared filesystem), and every node
must have this checkout installed: a job's command runs there in this process's working directory. The folder's
lock (folder.hold_folder) is held by this process; jobs on other nodes do not hold it.

Ray is an optional extra (`pip install -e ".[ray]"`), imported only here.
"""

import os
import subprocess

from phaforce_bench.app.runner.scheduler import RUNNER_PID, command, job_settings

RAY_EXTRA = 'pip install -e ".[ray]"'


def import_ray():
    try:
        import ray
    except ImportError:
        raise SystemExit(f"run --backend ray: Ray is not installed; it is an optional extra: {RAY_EXTRA}") from None
    return ray


def start(address=None, num_cpus=None):
    """Connect to the Ray cluster at `address` ("auto", HOST:PORT), or start a local instance with `num_cpus` CPUs
    (no address). Returns (ray, the cluster's CPU count, whether this call started it)."""
    ray = import_ray()
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, num_cpus=None if address else num_cpus, include_dashboard=False,
                 log_to_driver=False)
    return ray, int(ray.cluster_resources().get("CPU", 1)), started


def _job_in_worker(argv, log_path, cwd, env):
    """Runs in a Ray worker: the job's command in its own session, output appended to its log; its exit status.
    The command watches this worker (scheduler.watch_runner): a cancelled task's job ends with it."""
    with open(log_path, "a") as logfile:
        proc = subprocess.Popen(command(argv), stdout=logfile, stderr=subprocess.STDOUT, cwd=cwd,
                                env={**os.environ, **env, RUNNER_PID: str(os.getpid())}, start_new_session=True)
        return proc.wait()


class RayJob:
    """A submitted job, as the scheduler sees a process: poll() -> None while it runs, then its exit status;
    stop() cancels it."""

    def __init__(self, ray, ref, log_path):
        self.ray, self.ref, self.log_path = ray, ref, log_path
        self.code = None

    def poll(self):
        if self.code is None:
            ready, _ = self.ray.wait([self.ref], timeout=0)
            if ready:
                try:
                    self.code = self.ray.get(self.ref)
                except self.ray.exceptions.RayError as e:  # the task itself failed (a node lost, cancelled)
                    with open(self.log_path, "a") as log:
                        log.write(f"\nthe Ray task failed: {e}\n")
                    self.code = -1
        return self.code

    def stop(self):
        self.ray.cancel(self.ref, force=True)


def launcher(ray):
    """The scheduler's launch(job, logfile) for Ray: the job as a task asking for its slots as CPUs."""
    remote = ray.remote(_job_in_worker)
    env = job_settings()  # not this process's whole environment: a node has its own PATH and home
    if os.environ.get("PYTHONPATH"):
        env["PYTHONPATH"] = os.environ["PYTHONPATH"]
    cwd = os.getcwd()
    has_gpus = ray.cluster_resources().get("GPU", 0) > 0  # else a GPU request would never be scheduled

    def launch(job, logfile):
        log_path = os.path.abspath(logfile.name)
        ref = remote.options(num_cpus=job.slots, num_gpus=job.gpus if has_gpus else 0, name=job.name,
                             max_retries=0).remote(list(job.argv), log_path, cwd, env)
        return RayJob(ray, ref, log_path)

    return launch
