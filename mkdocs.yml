site_name: robotctl
site_description: A MuJoCo experiment harness for joint-space control of robot arms
docs_dir: docs
exclude_docs: |
  *.py
  __pycache__/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
      toc_depth: 3
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:  # the home page shows the README's install commands, not a copy of them
      base_path: [.]
      check_paths: true

extra_css:
  - assets/extra.css

hooks:
  - docs/references.py

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            members_order: source
            filters: ["!^_"]

validation:  # --strict turns each warning into a failure
  nav:
    omitted_files: warn   # a page under docs/ that the nav does not list
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - User guide:
      - The command line: guide/commands.md
      - Specs: guide/specs.md
      - Tasks: guide/tasks.md
      - Controllers: guide/controllers.md
      - Designed gains: guide/gains-auto.md
      - Check and verdicts: guide/check-and-verdicts.md
      - Conditions and verdict rules: check.md
      - Tuning: guide/tuning.md
      - Sweeps: guide/sweeps.md
      - Inverse kinematics: guide/ik.md
      - Any arm as it comes: guide/any-arm.md
      - The robots: guide/robots.md
      - The run folder: guide/run-folder.md
      - The rerun viewer: guide/viewer.md
      - From Python: guide/python.md
  - Reference:
      - Command line: reference/cli.md
      - Spec: reference/spec.md
      - Python API: reference/api.md
  - How it works:
      - How a run works: how-it-works.md
      - Architecture: architecture.md
      - Design notes: design-notes.md
  - Results beside the papers: results.md
  - Task space: task-space.md
  - Speed: speed.md
  - Development: development.md
