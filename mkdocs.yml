# The documentation site: `bash scripts/docs.sh` serves it locally; `scripts/test.sh` builds it with
# --strict, so a broken link, a missing page or an API reference that no longer resolves fails CI.
site_name: featherstar
site_description: Simulation, design, control and hardware toolkit for a feather-star swimming robot
docs_dir: docs
strict: true
theme:
  name: material
  features: [navigation.sections, navigation.indexes, content.code.copy, search.highlight]
  palette:
    - scheme: default
nav:
  - Home: index.md
  - Getting started: getting_started.ipynb
  - Guides:
      - One feather: feather.md
      - Design sweeps: sweep.md
      - The robot: robot.md
      - Swimming: swim.md
      - Calibration: calibrate.md
      - Video tracking: track.md
      - Hardware and firmware: hardware.md
      - Operator console: console.md
  - API reference: api/index.md
hooks:
  - docs/hooks/api_pages.py
plugins:
  - search
  - mkdocs-jupyter:
      execute: false          # the test suite runs the notebook (tests/examples); the site shows its code
      include_source: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            # Types live in the signatures; some docstrings document a pair of parameters at once.
            docstring_options: {warn_missing_types: false, warn_unknown_params: false}
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
exclude_docs: |
  hooks/
