"""Reproducing the paper's experiments in simulation, side by side with its tables.

``scenes_bench`` runs the 36 evaluation scenes with seeded pose perturbations;
``primitives_bench`` runs the primitive studies on small purpose-built scenes. Both
go through :mod:`.sweep` (parallel trials, one JSON record per trial, resumable) and
are written out by :mod:`.report` and :mod:`.primitives_report` (Markdown tables and
PNG figures). ``reference`` holds the paper's numbers. The CLI glue is
``desk_tamp.cli.bench_sweeps``.
"""
