site_name: hcs-gym
site_description: Learning, validating and replicating human control strategy in driving (Nechyba & Xu)
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

exclude_docs: |
  /hooks/

hooks:
  - docs/hooks/sphinx_roles.py

not_in_nav: |
  /compare/compare.md
  /rl/summary.md

nav:
  - Home: index.md
  - User guide:
      - The environment: environment.md
      - Demonstrations: demonstrations.md
      - Cascade learning: cascade.md
      - Similarity: similarity.md
      - The HCS agent and evaluation: hcs-agent.md
      - Input selection: input-selection.md
      - Baselines and comparison: baselines.md
      - Distributed runs (Ray): distributed.md
      - Model yourself: model-yourself.md
      - Teaching: teaching.md
      - Skill optimisation: skill-optimisation.md
  - Reproducing the article: reproducing.md
  - Benchmarks: benchmarks.md
  - Architecture: architecture.md
  - Security: security.md
  - Limits: limits.md
  - Robustness: robustness.md
  - API reference:
      - Environment: api/environment.md
      - Recordings and representation: api/data.md
      - Similarity and evaluation: api/scoring.md
      - Agents: api/agents.md

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            # Docstrings are reStructuredText-flavoured prose (roles such as :class:`X`, ``code``):
            # the sphinx parser renders them as text and never warns on them.
            docstring_style: sphinx
            show_source: false
            show_submodules: true
            show_root_heading: true
            show_root_full_path: true
            merge_init_into_class: true
            filters: ["!^_"]
            heading_level: 2
