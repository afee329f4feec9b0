site_name: cdpr-drake
site_description: Controllers of redundantly actuated cable-driven parallel robots on Drake's systems framework
docs_dir: docs
site_dir: site
strict: true
validation:
  anchors: warn
  unrecognized_links: warn
use_directory_urls: false
theme:
  name: material
  font: false            # system fonts: the site makes no request outside itself
  features:
    - navigation.sections
    - content.code.copy
  palette:
    primary: indigo
markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - pymdownx.emoji
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      check_paths: true
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            members_order: source
hooks:
  - tools/mkdocs_hooks.py
nav:
  - Home: index.md
  - Getting started: getting_started.md
  - Citing: citing.md
  - Tutorials:
      - Your own controller: tutorials/custom_controller.md
      - The realistic plant (notebook): tutorials/realistic_plant.md
      - Sweeps and Monte Carlo on Dask: tutorials/sweeps.md
      - The workspace: tutorials/workspace.md
      - A scenario for another robot: tutorials/another_robot.md
  - Reference:
      - Scenario file: reference/scenario.md
      - "Scenarios: files, layering, checks": reference/scenarios.md
      - Results folders and logs: reference/results.md
      - Faults and events: reference/faults.md
      - API: reference/api.md
  - Studies:
      - Table I reproduced: studies/table_i.md
      - The realistic plant: studies/realistic_plant.md
      - Which effect moves which cell: studies/fidelity.md
      - Composite adaptation: studies/composite.md
      - The workspace: studies/workspace.md
      - The payload sweep: studies/payload_sweep.md
      - Stretch-aware control: studies/true_pose.md
      - Damping: studies/damping.md
      - Planning: studies/planning.md
      - Sagging cables: studies/sagging_cables.md
      - Speed and waiting: studies/performance.md
  - Architecture: architecture.md
  - Theory:                # and every other page of docs/theory/, appended by tools/mkdocs_hooks.py
      - theory/index.md
