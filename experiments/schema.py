"""The tidy results schema: one row per run, and one row per (run, iteration) of the curve.

``experiments.store`` writes these; ``paper_figures`` and ``experiments.stats`` read them
(pandas, one call: ``pd.read_parquet``). Columns:

runs (``results/<experiment>/runs.parquet``, built from the per-run directories):

- ``run_key``: content hash of (experiment, algorithm + resolved params, problem, seed, budget)
- ``experiment``, ``algorithm`` (registry key), ``algorithm_label`` (display name; says
  "reconstructed" where the algorithm is), ``problem`` (scenario name: s1..s4, e1..e4, ...),
  ``seed``
- ``best_f``: final best cost (float64, may be inf)
- ``term_<name>``: the cost terms of the best candidate (``Problem.terms``)
- ``evaluations``, ``evaluations_discarded``, ``iterations``, ``wall_time``
- ``params``: the resolved algorithm parameters, JSON text
- ``best_x``: the best search vector, JSON list; ``path``: the decoded waypoints, JSON
  list of [x, y, z] rows, start and end included
- ``config_hash``, ``git_commit``, ``git_dirty``, ``versions`` (JSON), ``created``

curves (``results/<experiment>/curves.parquet``):

- ``run_key``, ``experiment``, ``algorithm``, ``problem``, ``seed``, ``iteration``,
  ``evaluations``, ``best``
"""

RUN_KEYS = ("experiment", "algorithm", "problem", "seed")
CURVE_COLUMNS = ("run_key", "experiment", "algorithm", "problem", "seed", "iteration",
                 "evaluations", "best")
