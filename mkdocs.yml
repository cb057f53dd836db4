site_name: dualgf
site_description: Example-based planning with Dual Gradient Fields, a Rust core with Python bindings
docs_dir: docs
strict: true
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
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
nav:
  - Home: index.md
  - Getting started: guides/using.md
  - Concepts:
      - Fields that ship, field files, native networks: concepts/fields.md
      - DualGF+: concepts/dualgf-plus.md
      - Image-based DualGF: concepts/image-fields.md
      - State layouts and variable object counts: concepts/state-layout.md
  - Families:
      - Navigation and Tracking: families/navigation.md
      - Ball Rearrangement: families/balls.md
      - Room Rearrangement: families/rooms.md
  - Guides:
      - Learned baselines: guides/learned-baselines.md
      - Adding a task family: guides/adding-a-family.md
      - Sweeps on Ray: guides/sweeps.md
  - Reproduction:
      - Navigation and Tracking: reproduction/navigation.md
      - Field quality: reproduction/field-quality.md
      - Ball fields: reproduction/ball-fields.md
      - Ball Rearrangement: reproduction/balls.md
      - Room Rearrangement: reproduction/rooms.md
      - Pictures: reproduction/pictures.md
  - Benchmarks: benchmarks.md
  - Architecture: architecture.md
  - Safety of files and limits: safety.md
  - Development: development.md
  - API:
      - dualgf: api/dualgf.md
      - Planners: api/planners.md
      - Fields: api/fields.md
      - Families: api/families.md
      - Sweeps: api/sweeps.md
      - The compiled core: api/core.md
