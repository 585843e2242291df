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
  - The chapter, reproduced: reproduction.md
  - Estimation: estimation.md
  - Navigator and safety:
      - The default navigator: navigator.md
      - Safety filter: safety.md
      - Faults: faults.md
  - Benchmarks: benchmark.md
  - Point clouds: point-clouds.md
  - Physics plants: physics.md
  - ROS 2: ros.md
  - Browser 3D view: view.md
  - Command line:
      - Commands: cli.md
      - Outputs: outputs.md
  - Scenarios:
      - Scenario files: scenarios.md
      - Format reference: scenario-format.md
      - Bad input and fuzzing: bad-input.md
  - API:
      - Python API: python-api.md
      - Rust API: rust-api.md
      - Tutorial notebook: tutorial.md
not_in_nav: |
  chapter/*.md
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
