site_name: mmrbd
site_description: Rigid-body dynamics and control of wheeled mobile manipulators, on Pinocchio
repo_name: mmrbd
docs_dir: docs
site_dir: site
strict: true
hooks:
  - docs/hooks/stage_sources.py
exclude_docs: |
  hooks/
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.details

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [build/docs-src]   # the installed layout, staged by docs/hooks/stage_sources.py
          options:
            docstring_style: google
            docstring_options:
              # "kp, kd: ..." documents two parameters in one line; griffe would warn
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: false
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Your robot: your-robot.md
  - Conventions: conventions.md
  - Recordings and viewers: recordings.md
  - Papers:
      - Morales, Sira-Ramírez, Somolinos (GPI): papers/gpi.md
      - Rigatos et al. (flatness + Kalman): papers/rigatos.md
      - Dong and Xu (robust control): papers/dongxu.md
      - The papers' figures side by side: paper_figures.md
  - Reliability and speed:
      - reliability.md
      - The speed record: speed.md
  - API reference:
      - api/index.md
      - mmrbd: api/mmrbd.md
      - Models: api/models.md
      - Simulation and results: api/simulation.md
      - Robustness tools: api/robustness.md
      - Viewing and recording: api/viewing.md
      - URDF and xacro: api/urdf.md
      - Scenarios: api/scenarios.md
      - Controllers: api/controllers.md
