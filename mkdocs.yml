# The documentation site: `pip install ".[docs]" && mkdocs build --strict` (or `mkdocs serve`).
# tests/test_docs.py builds it with --strict, so a warning fails CI.
site_name: continuum-nav
site_description: Reactive navigation of multi-segment tendon-driven continuum robots
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  *.json
  ros/*.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Getting started: index.md
  - Conventions: design.md
  - Scenario format: scenario-format.md
  - Estimation: estimation.md
  - Command line: cli.md
  - Python API: python-api.md
  - Rust API: rust-api.md
  - ROS 2: ros.md
  - The chapter, reproduced: chapter/chapter.md
  - Safety filter: safety.md
  - Point clouds: point-clouds.md
  - Benchmark: benchmark.md
  - Faults: faults.md
  - Tutorial notebook: tutorial.md
not_in_nav: |
  bench/*.md
  bench-hard/*.md
  physics/*.md
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
hooks:
  - scripts/mkdocs_hooks.py
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
