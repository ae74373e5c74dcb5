"""The letters experiment as an application (paper §5.1, §6.1.1, §6.2.1, §6.3).

The domain's data and scoring live in :mod:`klfd.letters`; here:

- :mod:`.experiment`: learning and scoring every letter and input type;
- :mod:`.summary`: the Fig. 14 tables and the paper's findings;
- :mod:`.figures`: PNG figures; :mod:`.results_files`: ``letters.csv`` and
  ``letters.parquet``;
- :mod:`.collect`: the demonstration page served on 127.0.0.1
  (``collect_page.html``).
"""
