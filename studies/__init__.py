"""Document generators: they run shipped scenarios and write the pages under ``docs/``.

Not part of the library (``auv_env``); run from a checkout:

* ``python -m studies.paper docs/paper``: the paper's Section 4 on the reduced plant
  (:mod:`studies.paper`, figures in :mod:`studies.paper_figures`), page ``docs/paper_results.md``.
* ``python -m studies.study docs/assumptions --runs runs/study``: the paper's assumptions on the
  6-DOF plant (:mod:`studies.study`: runs in :mod:`studies.study_runs`, trim and linearization in
  :mod:`studies.trim`, figures in :mod:`studies.figures`, tables in :mod:`studies.markdown`), page
  ``docs/assumptions.md``.

Every figure is drawn with :mod:`auv_env.views.plotting`, the layer ``auv report`` and
``auv assumptions`` use.
"""
