site_name: adhoc-torchrl
site_description: Ad hoc teamwork in TorchRL, learned world and teammate models with batched UCT planning in the pursuit domain
docs_dir: docs
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
nav:
  - Home: index.md
  - The pursuit world and its teams: world.md
  - Planning: planning.md
  - Learning: learning.md
  - The run directory: run-directory.md
  - Configuration: configuration.md
  - Experiments:
      - The thesis's table: experiments/thesis-table.md
      - The thesis's claims: experiments/claims.md
      - Team switch at 5x5: experiments/team-switch-5.md
      - Team switch at 10x10: experiments/team-switch-10.md
      - plastic at 20x20, one tree and depth 20: experiments/plastic-20x20-search.md
  - Performance: performance.md
  - Design notes: design-notes.md
  - Citing: citing.md
# docs/results links to the repository's results/: the charts are published with the site,
# the rest of results/ (run records, reports) is read in the repository.
exclude_docs: |
  /results/**
  !/results/**/*.png
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
markdown_extensions:
  - tables
  - admonition
  - attr_list
  - def_list
  - footnotes
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
