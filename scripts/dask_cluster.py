"""A Dask cluster on a batch scheduler (Slurm, PBS, SGE, LSF) for rbfnet's CFD campaigns.

Starts a Dask scheduler here (a login node, or a small job of its own), asks the batch system for
``--workers`` jobs of one single-threaded worker each (one CFD case per core, which is what pays
on the OpenFOAM levels' 9k-18k-cell meshes), writes the scheduler file, and serves until Ctrl-C.
Then, from anywhere that sees the shared filesystem:

    rbfnet simulate --model openfoam-rans ... --scheduler /shared/scheduler.json --cache /shared/rbfnet
    python train.py --config configs/NAME.yaml --scheduler /shared/scheduler.json data.case_dir=/shared/rbfnet

The workers need rbfnet (the same version) and OpenFOAM: ``--prologue`` lines run in each job
before the worker starts (``--prologue "module load openfoam" --prologue "source ~/venv/bin/activate"``).
A worker whose job ends (walltime, preemption) has its case run again by another, from the case's
last write. ``--dry-run`` prints the job script and submits nothing.

Needs ``dask-jobqueue`` (``pip install dask-jobqueue``).

    python scripts/dask_cluster.py --kind slurm --workers 16 --queue NAME --walltime 04:00:00 \\
        --scheduler-file /shared/scheduler.json [--memory 4GB] [--account A] [--extra "--constraint=x"]
"""

from __future__ import annotations

import argparse
import sys
import time

#: --kind -> the dask-jobqueue class
KINDS = {"slurm": "SLURMCluster", "pbs": "PBSCluster", "sge": "SGECluster", "lsf": "LSFCluster"}


def build(args):
    """The dask-jobqueue cluster object (its scheduler runs in this process; no job is submitted)."""
    try:
        import dask_jobqueue
    except ImportError:
        sys.exit("scripts/dask_cluster.py needs dask-jobqueue: pip install dask-jobqueue")
    cls = getattr(dask_jobqueue, KINDS[args.kind])
    options = dict(
        cores=1,  # one thread, one process: one case at a time per worker
        processes=1,
        memory=args.memory,
        walltime=args.walltime,
        job_script_prologue=list(args.prologue or []),
        job_extra_directives=list(args.extra or []),
        scheduler_options={"host": args.host} if args.host else {},
    )
    if args.queue:
        options["queue"] = args.queue
    if args.account:
        options["account" if args.kind != "lsf" else "project"] = args.account
    return cls(**options)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kind", choices=sorted(KINDS), required=True, help="the batch system")
    ap.add_argument("--workers", type=int, default=4, help="worker jobs (one core and one case each)")
    ap.add_argument("--queue", help="queue or partition")
    ap.add_argument("--account", help="account or project to charge")
    ap.add_argument("--walltime", default="04:00:00", help="each worker job's walltime (HH:MM:SS)")
    ap.add_argument("--memory", default="4GB", help="memory per worker job (an 18k-cell RANS case needs < 1 GB)")
    ap.add_argument("--prologue", action="append", help="a shell line run in each job before its worker")
    ap.add_argument("--extra", action="append", help="an extra batch directive, e.g. --extra=--constraint=x")
    ap.add_argument("--host", help="the interface address the scheduler listens on (default: dask's choice)")
    ap.add_argument("--scheduler-file", help="write the scheduler's address here (for --scheduler FILE)")
    ap.add_argument("--dry-run", action="store_true", help="print the job script and submit nothing")
    args = ap.parse_args(argv)
    if args.workers < 1:
        ap.error("--workers must be >= 1")
    cluster = build(args)
    try:
        if args.dry_run:
            print(cluster.job_script())
            return 0
        from distributed import Client

        client = Client(cluster)
        if args.scheduler_file:
            client.write_scheduler_file(args.scheduler_file)
        cluster.scale(args.workers)
        print(f"scheduler {cluster.scheduler_address}; {args.workers} worker job(s) requested", flush=True)
        if args.scheduler_file:
            print(f"scheduler file {args.scheduler_file}: pass it as --scheduler", flush=True)
        try:
            while True:
                n = len(client.scheduler_info()["workers"])
                print(f"\r{n}/{args.workers} workers connected", end="", flush=True)
                time.sleep(10)
        except KeyboardInterrupt:
            print("\nstopping the cluster (its worker jobs are cancelled)")
        client.close()
    finally:
        cluster.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
