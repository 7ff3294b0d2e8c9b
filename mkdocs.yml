site_name: planexec
site_description: Robust execution of PDDL2.1 temporal plans as Gymnasium and PettingZoo environments
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

nav:
  - Home: index.md
  - Environments:
      - planexec/Delivery-v0: delivery-v0.md
      - planexec/Dispatch-v0: dispatch-v0.md
      - PettingZoo and RLlib: pettingzoo.md
  - Use with other libraries: libraries.md
  - The stochastic model: stochastic-model.md
  - Your own PDDL2.1 domain: own-domain.md
  - Papers:
      - "000: dispatching, Table 4a": paper-000.md
      - "001: situated replanning": paper-001.md
      - "002: macro repair": paper-002.md
      - "003: repairing trees": paper-003.md
      - Learned dispatchers: learned.md
  - Leaderboard: leaderboard.md
  - Benchmarks: benchmarks.md
  - Reproducibility: reproducibility.md
  - Planners: planners.md
  - The compiled Task: task.md
  - Architecture: architecture.md
  - Tests: tests.md
  - Contributing: contributing.md

# every link and anchor checked: with strict, a broken one fails the build
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

exclude_docs: |
  *.py

hooks:
  - docs/hooks.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 3
            docstring_style: google
            show_signature_annotations: true
            separate_signature: true
