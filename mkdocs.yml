# The documentation site: `make docs` builds it into build/site (tests/test_docs.py builds it with --strict).
site_name: uav-threat-env
site_description: A Gymnasium environment for UAV avoidance of sudden static and moving threats, with classical planners, RL agents and a benchmark.
docs_dir: docs
site_dir: build/site
# the generator and the hooks live beside the pages; the episode files are read by the generator
exclude_docs: |
  *.py
  __pycache__/
  results/*/episodes.csv.gz
hooks:
  - docs/hooks.py
extra_css:
  - stylesheets/extra.css
theme:
  name: material
  font: false  # the system fonts: no request to a font service, so the site works offline
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
      toggle: {icon: material/brightness-7, name: dark mode}
    - scheme: slate
      primary: indigo
      toggle: {icon: material/brightness-4, name: light mode}
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/griffe_runtime_docs.py:RuntimeDocstrings
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            merge_init_into_class: true
            show_if_no_docstring: false
            heading_level: 2
markdown_extensions:
  - tables
  - admonition
  - attr_list
  - md_in_html
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The environment: environment.md
  - Scenarios and suites: scenarios.md
  - Wind and imperfect sensing: disturbances.md
  - Planners:
      - The paper's planner: planners/paper.md
      - Where we read the paper: planners/reading.md
      - The paper's figures: paper/README.md
      - Table 1: paper/table1.md
      - Other planners: planners/others.md
  - Benchmark:
      - Benchmark and protocol: benchmark.md
      - Leaderboard: leaderboard.md
      - Across training seeds: seed_stats.md
      - Result files: results/index.md
  - Training:
      - Training agents: training.md
      - Shipped models: models.md
  - Scaling out on Ray: ray.md
  - Performance: performance.md
  - Gallery: gallery.md
  - API reference:
      - uav_threat_env: api/env.md
      - baselines: api/baselines.md
      - train: api/train.md
  - Engineering notes:
      - notes/index.md
      - Scenario suites (0.3): notes/suites.md
      - paper-multi: notes/paper-multi.md
      - DWA and VO: notes/dwa-vo.md
      - RL (0.3): notes/rl.md
      - RL (0.4): notes/rl-0.4.md
      - Batched vector env: notes/vector.md
      - Batched env, second pass: notes/vec2.md
      - Reset cost: notes/reset.md
      - Ray: notes/ray.md
  - Changelog: changelog.md
