# The documentation site: `make docs` builds it into site/ (`mkdocs build --strict`, also in CI).
site_name: geardyn
site_description: Nonlinear dynamics of spur gear transmissions
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [python]
          options:
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
            docstring_style: sphinx
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Your own gear pair: own-gear-pair.md
  - Command line: cli.md
  - Configuration reference: config.md
  - Frequency response: frequency.md
  - Basins of attraction: basins.md
  - Gear trains: trains.md
  - Planetary sets: planetary.md
  - The paper reproduced: paper.md
  - Theory:
      - The model: model.md
      - Mesh stiffness: stiffness.md
      - Damaged and modified teeth: damage.md
      - Dynamics: dynamics.md
      - Convergence through impacts: convergence.md
      - Floquet and Lyapunov: floquet.md
      - Grazing: grazing.md
      - Assumptions: assumptions.md
      - Calibration: calibration.md
  - Validation: validation.md
  - Performance: performance.md
  - Parameter maps on a cluster: cluster.md
  - Architecture: architecture.md
  - API reference: api.md
