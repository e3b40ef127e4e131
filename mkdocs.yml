# The documentation site: `mkdocs serve` (live) or `mkdocs build` (into site/).
# strict: every warning (a broken link or anchor, a page missing from the nav, an API
# reference that does not resolve) fails the build; tests/test_docs_site.py runs it.
site_name: evogait
site_description: >-
  Evolve walking gaits for small servo humanoids (the Robotis Bioloid Premium) in MuJoCo.
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  _mkdocs/
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  # The Quick start and the command table live in README.md (between its
  # `--8<-- [start:...]` / `[end:...]` comments) and are included from there.
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
hooks:
  - docs/_mkdocs/tables.py   # README's `\|` in code spans of tables, as GitHub shows it
plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            # Google-style docstrings; their `Example:` sections render as doctest code.
            extensions:
              - docs/_mkdocs/examples.py:ExampleSections
            docstring_style: google
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
nav:
  - Home: index.md
  - Commands: commands.md
  - Model:
      - Robot model: robot.md
      - Servo model: servo.md
      - Simulation and metrics: simulation.md
      - Gaits: gaits.md
      - Meshes: meshes.md
  - Search:
      - Evolution: evolution.md
      - Strategies: strategies.md
      - Repertoire and steering: repertoire.md
      - Robustness: robustness.md
  - Running:
      - Evaluation backends: evaluation.md
      - GPU evaluation: gpu.md
      - Results: results.md
      - Logging: logging.md
      - Gymnasium environment: gymnasium.md
      - Benchmarks: benchmarks.md
  - Real robot:
      - On the real robot: hardware.md
      - Identification: identification.md
      - Your robot: your_robot.md
      - Driving: driving.md
  - Code:
      - Source layout: layout.md
      - Architecture: architecture.md
      - MuJoCo Warp feasibility: warp_feasibility.md
  - API reference:
      - Gaits: api/gait.md
      - Simulation: api/sim.md
      - Robots: api/robot.md
      - Evolution: api/evolve.md
      - Fitness and metrics: api/fitness.md
      - Robustness: api/robust.md
      - Balance: api/balance.md
      - Driving: api/steer.md
      - Hardware: api/hardware.md
      - Identification: api/identify.md
      - Gymnasium environments: api/envs.md
