# `make docs`: the pages under docs/ and an API reference rendered from the
# docstrings (mkdocstrings, Google style). Built with --strict in CI: any
# warning (a broken link, a docstring argument that is not in the signature)
# fails the build.
site_name: footplace
site_description: Robust foot-placement control for walking robots
docs_dir: docs
site_dir: build/site
theme:
  name: mkdocs
nav:
  - Home: index.md
  - The study: study.md
  - Walking in 3D: 3d.md
  - Realistic noise: noise.md
  - The MuJoCo biped: mujoco.md
  - Humanoids (G1, T1): humanoids.md
  - Your own humanoid: your-robot.md
  - Reliability: reliability.md
  - Benchmark: benchmark.md
  - Controllers: controllers.md
  - Write your own controller: own-controller.md
  - Your own simulator and robot loop: your-simulator.md
  - Performance: performance.md
  - Assumptions: assumptions.md
  - API reference:
      - Overview: api/index.md
      - models: api/models.md
      - estimation: api/estimation.md
      - control: api/control.md
      - sensing: api/sensing.md
      - sim: api/sim.md
      - experiments: api/experiments.md
      - plots: api/plots.md
      - benchmark: api/benchmark.md
      - errors: api/errors.md
markdown_extensions:
  - tables
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            docstring_options:
              warn_missing_types: false  # units and shapes are in the text, not in annotations
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            heading_level: 2
