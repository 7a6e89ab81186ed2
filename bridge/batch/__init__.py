"""``sitl batch``: scenario suites and Monte Carlo runs of the built-in autopilot.

A suite (``suite``: the TOML format, ``cases``: the cases and their stable names,
``expect``: what each must show) is flown case by case (``flight``: one case as the
``sitl fly`` request it is) on a local pool of worker processes (``pool``) or on Ray
(``ray_backend``); ``engine`` runs the batch (progress, fail-fast, Ctrl-C, resume) and
writes the results (``results``: results.jsonl, ``junit``: junit.xml, ``table``: the
printed table, ``plots``). May import ``bridge.run`` and ``sitl``; Ray only in
``ray_backend``, and only when asked for.
"""
