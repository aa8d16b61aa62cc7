# The documentation site (issue #30): `mkdocs serve` to read it, `mkdocs build --strict` to check it
# (tests/unit/test_docs_site.py builds it so, and a broken link or a page left out of the nav fails;
# not with -q, which silences the warnings strict mode counts).
site_name: sqkf — cooperative robots that learn to push a box
site_description: Wang (UBC 2008), Sequential Q-learning with Kalman filtering, as a distributed system over Zenoh
docs_dir: docs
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
nav:
  - Home: index.md
  - Quick start: quickstart.md
  - Design:
      - Architecture: architecture.md
      - The thesis in the code: thesis.md
      - The command line: commands.md
      - Command-line reference: cli.md
  - Results:
      - The thesis experiment: results.md
      - Benchmarks: benchmarks.md
  - Guides:
      - Across a LAN: lan.md
      - Faults and a secured LAN: faults-and-tls.md
      - The robot: robot.md
      - The vision agent: vision.md
      - Real Pioneers: pioneer.md
      - The first-version system: first-version.md
      - MARL tooling: marl.md
      - Experiments on a Ray cluster: cluster.md
      - Watching a world: watching.md
  - Development: development.md
validation:  # --strict then fails on any of these
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
