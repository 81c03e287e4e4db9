"""The paper's reproduction report: ``make report`` (``python -m report``) writes ``reports/``.

- ``build``: the run of the real services and every section of ``reports/README.md``
  (:func:`report.build.run`);
- ``algorithm2``: its Algorithm 2 sections (output-only sensors).
"""
