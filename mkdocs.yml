site_name: whipple-rl
site_description: Reinforcement learning for path following with the Whipple benchmark bicycle (Exudyn, TorchRL)
repo_name: whipple-rl
docs_dir: docs
site_dir: site
strict: true

# docs/dev/ holds the contracts between the packages (for contributors, with CONTRIBUTING.md): not part of the site
exclude_docs: |
  dev/
  tutorials/_*.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow
  palette:
    - scheme: default
      primary: indigo
      toggle:
        icon: material/brightness-7
        name: dark mode
    - scheme: slate
      primary: indigo
      toggle:
        icon: material/brightness-4
        name: light mode

hooks:
  - docs/tutorials/_render.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

extra_javascript:
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            extensions:
              - docs/tutorials/_griffe_docstrings.py:ParameterLines
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: false
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
            merge_init_into_class: true
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false

nav:
  - Home: index.md
  - Concepts: concepts.md
  - Guides:
      - The bicycle: bicycle.md
      - Paths: paths.md
      - The environment: environment.md
      - Custom transforms: custom-transforms.md
      - Training: training.md
      - Evaluation: evaluation.md
      - Baseline controller: baseline.md
      - Results: results.md
      - Robustness: robustness.md
      - Learning benchmark: learning-benchmark.md
  - Tutorials:
      - 1. Ride and look: tutorials/01-ride-and-look.md
      - 2. Custom transforms: tutorials/02-custom-transforms.md
      - 3. Training with the curriculum: tutorials/03-training.md
      - 4. Evaluating and explaining: tutorials/04-evaluating-explaining.md
      - 5. Sweeps over settings and seeds: tutorials/05-sweeps.md
      - 6. The bicycle model: tutorials/06-bicycle-model.md
  - API reference:
      - whipple_rl.bicycle: api/bicycle.md
      - whipple_rl.paths: api/paths.md
      - whipple_rl.settings: api/settings.md
      - whipple_rl.envs: api/envs.md
      - whipple_rl.transforms: api/transforms.md
      - whipple_rl.trainers: api/trainers.md
      - whipple_rl.control: api/control.md
      - whipple_rl.evaluation: api/evaluation.md
      - whipple_rl.explain: api/explain.md
