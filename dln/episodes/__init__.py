"""The one layer that runs episodes, for every tool that runs them: scripts/evaluate
(dln.evaluation.evaluate), scripts/collect (dln.ros.collect), the DAgger phases (through
those two) and scripts/navigate (its NAME=VALUE options).

- options.py: the NAME=VALUE parser and the engine's options (--workers, --engine,
  --scheduler, --scheduler-file, --bags);
- tasks.py: what crosses between a tool and its workers (StackSpec, tasks, results, bags);
- engine.py: open_engine(), the engine a tool runs its tasks on;
- pool.py: episode worker processes on this machine (--engine pool, and the process each
  Dask worker holds);
- dask_engine.py: Dask as the engine, one warm stack per Dask worker (docs/cluster.md);
- versions.py: what every Dask worker must share with the client.

Imports go one way: the tools and the episode worker import this package, and it imports
nothing of dln but the root (dln.REPO) and dln.checkout; it starts the episode worker as a program
(`python3 -m dln.ros.episode_worker`), never imports it (test/pytest/test_import_graph.py).
"""
