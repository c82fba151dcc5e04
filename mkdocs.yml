site_name: planar_biped
site_description: Energy-optimal walking and running of planar five-link bipeds, and the walk-to-run transition speed
repo_url: https://github.com/planar-biped/planar_biped
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            docstring_style: google
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
  - mkdocs-jupyter:
      execute: !ENV [PLANAR_BIPED_DOCS_EXECUTE, true]
      include: ["notebooks/*.ipynb"]
      allow_errors: false
nav:
  - Home: index.md
  - Guides:
      - The command line: cli.md
      - Swapping the robot: robots.md
      - The physics and conventions: physics.md
      - File formats: file-formats.md
      - The sequence file: sequence-file.md
      - Architecture: architecture.md
      - What the package refuses: hardening.md
  - Results:
      - Results: results.md
      - Convergence in the parametrization: convergence.md
      - The paper's claims: claims.md
      - Fidelity to the paper: fidelity.md
      - Validation in MuJoCo: validation.md
      - Performance: performance.md
  - Notebooks:
      - The model: notebooks/01_model.ipynb
      - Walking: notebooks/02_walking.ipynb
      - Running: notebooks/03_running.ipynb
      - The transition speed: notebooks/04_transition.ipynb
      - Your robot: notebooks/05_your_robot.ipynb
      - The transition maneuver: notebooks/06_transition_maneuver.ipynb
  - API reference:
      - Overview: api/index.md
      - Robots: api/model.md
      - Gaits: api/gaits.md
      - Studies: api/study.md
      - Collocation: api/collocation.md
      - Simulation: api/sim.md
      - Validation: api/validate.md
      - Pictures: api/viz.md
      - Files and errors: api/files.md
