# The docs site: pip install -e ".[docs]" && mkdocs build --strict (CI builds it; mkdocs serve to preview).
site_name: antmarch
site_description: PettingZoo parallel environments for multi-agent path planning, led by ant colony planners.
docs_dir: docs
site_dir: build/site
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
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
      handlers:
        python:
          paths: [build/docs-src]  # laid out by docs/hooks.py: antmarch/ as links to envs/, planners/, agents/
          options:
            docstring_style: null
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Environments:
      - evacuation_v0: evacuation.md
      - mountain_march_v0: mountain-march.md
  - Formats:
      - Scenes: scenes.md
      - Terrains: terrains.md
  - Using it:
      - Policies and the comparison: policies.md
      - Training with each library: training.md
      - The benchmark: benchmark.md
  - Results:
      - The paper's experiments: experiments.md
      - Crowd validation: crowd.md
      - Web3D replay: web3d.md
      - Speed: speed.md
  - Inside:
      - How it fits together: architecture.md
      - Adding an env: adding-an-env.md
