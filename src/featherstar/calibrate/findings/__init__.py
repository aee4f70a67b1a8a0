"""The source's findings: the table of findings and their predicates (``table``, with
``findings.toml``), the search over plausible parameters (``search``) and its summary (``report``)."""
