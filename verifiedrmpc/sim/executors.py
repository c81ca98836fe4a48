"""Where a campaign's runs execute: in this process, in a pool of worker processes, or on a Dask
cluster.

Each executor takes the planned runs (:class:`~verifiedrmpc.sim.campaign.RunSpec`), the design,
the controller options and the function that runs one spec, and fills ``results`` (run index ->
summary) as runs finish, calling ``bar.update(1)`` for each.  Every executor runs on the design
rebuilt from its JSON form (:func:`design_payload`): once per worker process, once per Dask
worker thread, or once in-process, so that no result depends on where the runs went.  A run
that raises, a worker process that dies or a failing cluster raises :class:`CampaignError`
naming the run; an interrupt propagates after the pending runs are cancelled and the worker
processes this campaign started are stopped.
"""

import hashlib
import json
import multiprocessing
import signal
import threading
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

from ..errors import CampaignError

__all__ = ["START_METHOD", "design_payload", "design_from_payload", "in_index_order", "run_in_process",
           "run_in_pool", "run_on_dask"]

#: Start method of the worker processes: ``fork`` would copy the parent's threads' locks (tqdm's
#: monitor, a Dask client) into the children; ``forkserver`` starts them from a clean process.
START_METHOD = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"

#: Seconds to wait for a terminated worker process to exit.
_JOIN_TIMEOUT_S = 10.0


def design_payload(design):
    """What a worker needs to rebuild the design: its JSON text (with a hash naming it) and the
    plant (a plant file's design cannot be reloaded by name)."""
    text = json.dumps(design.to_json())
    return {"key": hashlib.sha256(text.encode("utf-8")).hexdigest(), "design_json": text, "plant": design.plant}


def design_from_payload(payload):
    """The design :func:`design_payload` describes, rebuilt from its JSON text."""
    from ..rmpc.offline import Design
    return Design.from_json(json.loads(payload["design_json"]), plant=payload["plant"])


def in_index_order(results):
    """The summaries of ``results`` (run index -> summary), sorted by run index."""
    return [results[i] for i in sorted(results)]


def _failure(spec, exc, done):
    return CampaignError(f"campaign run {spec.index} (strategy {spec.strategy}, seed {spec.seed}) failed: "
                         f"{type(exc).__name__}: {exc}; the pending runs were cancelled",
                         failed_run=spec, completed_runs=done)


# ----------------------------------------------------------------------------- in this process
def run_in_process(specs, design, options, run, bar, results):
    """Run the specs one after the other in this process."""
    design = design_from_payload(design_payload(design))     # the same design the workers rebuild
    for spec in specs:
        try:
            results[spec.index] = run(spec, design, options)
        except Exception as exc:
            raise _failure(spec, exc, in_index_order(results)) from exc
        bar.update(1)


# ----------------------------------------------------------------------------- worker processes
_WORKER = {}


def _init_pool_worker(payload, options):
    """Process-pool initializer: ignore Ctrl-C (the parent handles it and stops the workers),
    rebuild the design once."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _WORKER["design"] = design_from_payload(payload)
    _WORKER["options"] = options


def _pool_run(spec, run):
    return run(spec, _WORKER["design"], _WORKER["options"])


class _RecordingContext:
    """A multiprocessing context that keeps every process started through it: the pool creates
    its workers with its context's ``Process``, so the campaign knows which processes are its
    own and can stop exactly those (without reading the executor's internals)."""

    def __init__(self, context):
        self._context = context
        self.processes = []

    def Process(self, *args, **kwargs):  # noqa: N802 - the name of the context's factory
        process = self._context.Process(*args, **kwargs)
        self.processes.append(process)
        return process

    def __getattr__(self, name):
        return getattr(self._context, name)


def _stop_pool(executor, processes):
    """Cancel the pending runs and stop the worker processes this campaign started (a run in
    progress is not waited for; a process an interrupt caught before it started has nothing to
    stop)."""
    processes = [p for p in processes if p.pid is not None]
    executor.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(_JOIN_TIMEOUT_S)


def run_in_pool(specs, design, options, run, bar, results, workers):
    """Run the specs on ``workers`` worker processes (started by :data:`START_METHOD`); each
    rebuilds the design once."""
    context = _RecordingContext(multiprocessing.get_context(START_METHOD))
    executor = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_init_pool_worker,
                                   initargs=(design_payload(design), options))
    try:
        futures = {executor.submit(_pool_run, spec, run): spec for spec in specs}
        for future in as_completed(futures):
            spec = futures[future]
            try:
                results[spec.index] = future.result()
            except BrokenProcessPool as exc:
                raise CampaignError(f"a campaign worker process died (run {spec.index}, strategy {spec.strategy}, "
                                    f"seed {spec.seed}, or another run of the same worker): {exc}; the pending "
                                    f"runs were cancelled (workers start by {START_METHOD} and import the main "
                                    "module: a script must call run_campaign under if __name__ == '__main__')",
                                    failed_run=spec, completed_runs=in_index_order(results)) from exc
            except Exception as exc:
                raise _failure(spec, exc, in_index_order(results)) from exc
            bar.update(1)
    except BaseException:
        _stop_pool(executor, context.processes)
        raise
    executor.shutdown(wait=True)


# ----------------------------------------------------------------------------- Dask
_DASK_LOCAL = threading.local()


def _dask_run(spec, payload, options, run):
    """A Dask task: the design is rebuilt once per worker thread (a design's evaluators are not
    shared between threads) and cached under the payload's hash."""
    cached = getattr(_DASK_LOCAL, "design", None)
    if cached is None or cached[0] != payload["key"]:
        cached = (payload["key"], design_from_payload(payload))
        _DASK_LOCAL.design = cached
    return run(spec, cached[1], options)


def _dask_client(scheduler):
    try:
        from dask import distributed
    except ImportError as exc:
        raise CampaignError("running a campaign on a Dask cluster needs the optional dependency dask[distributed]: "
                            "install the extra with pip install 'verifiedrmpc[dask]'") from exc
    if isinstance(scheduler, distributed.Client):
        return distributed, scheduler, False
    if not isinstance(scheduler, str):
        raise TypeError(f"scheduler: expected a Dask scheduler address ('tcp://host:port') or a "
                        f"dask.distributed.Client, got {type(scheduler).__name__}")
    try:
        return distributed, distributed.Client(scheduler), True
    except (OSError, TimeoutError) as exc:
        raise CampaignError(f"cannot connect to the Dask scheduler at {scheduler}: {exc}") from exc


def run_on_dask(specs, design, options, run, bar, results, scheduler):
    """Run the specs on a Dask cluster: ``scheduler`` is an address (the client is closed
    afterwards) or a ``dask.distributed.Client`` (left open).  The design goes over once."""
    distributed, client, own = _dask_client(scheduler)
    futures = []
    try:
        shipped = client.scatter(design_payload(design), broadcast=True)     # the design goes over once
        futures = client.map(_dask_run, specs, payload=shipped, options=options, run=run, pure=False)
        by_key = {f.key: spec for f, spec in zip(futures, specs)}
        for future in distributed.as_completed(futures):
            spec = by_key[future.key]
            try:
                results[spec.index] = future.result()
            except Exception as exc:
                raise _failure(spec, exc, in_index_order(results)) from exc
            bar.update(1)
    except BaseException:
        if futures:
            client.cancel(futures)
        raise
    finally:
        if own:
            client.close()
