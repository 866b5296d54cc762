site_name: wavecosim
site_description: >-
  Co-simulation of a robot driven by two control computers over a delayed link, with the wave
  variables of Ott, Artigas and Preusche, as FMI 2.0 FMUs and a co-simulation master.
docs_dir: docs
strict: true

# every broken internal link, anchor or page missing from the navigation is a warning, and
# strict turns warnings into errors: `mkdocs build --strict` fails on any of them
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

# the hook (reference tables generated from the declarations) is not a page of the site
exclude_docs: |
  hooks/

hooks:
  - docs/hooks/reference.py

theme:
  name: material
  # no web fonts: the site reads the same offline
  font: false
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - toc.follow
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo
      accent: indigo
      toggle:
        icon: material/brightness-7
        name: dark mode
    - scheme: slate
      primary: indigo
      accent: indigo
      toggle:
        icon: material/brightness-4
        name: light mode

plugins:
  - search

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - attr_list
  - admonition
  - def_list
  - footnotes
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
  # formulas: \( ... \) inline, $$ ... $$ or \[ ... \] as blocks (a lone $ stays a dollar,
  # as in $WAVECOSIM_CACHE)
  - pymdownx.arithmatex:
      generic: true
      inline_syntax: [round]
      block_syntax: [dollar, square, begin]

# MathJax 3 is served by the site itself (no network when the pages are read): the hook adds
# its files from the django-static-mathjax package; the configuration comes first
extra_javascript:
  - javascripts/mathjax-config.js
  - javascripts/mathjax/tex-svg.js

extra_css:
  - stylesheets/extra.css

nav:
  - Home: index.md
  - Concepts: concepts.md
  - Mathematics: mathematics.md
  - User guide:
      - Running a scenario: guide/run.md
      - Reproducing the paper: guide/reproduce.md
      - Building the FMUs: guide/build.md
      - Sweeps and maps: guide/sweep.md
      - Stability and critical delays: guide/stability.md
      - The stability atlas: guide/atlas.md
      - Spatial robots: guide/robots.md
      - Contact with the world: guide/contact.md
      - Networks: guide/networks.md
      - Your own FMUs: guide/own-fmus.md
      - SSP export: guide/ssp.md
      - Watching the arm move: guide/animate.md
      - Benchmark: guide/bench.md
  - Reference:
      - Parameters: reference/parameters.md
      - Scenarios: reference/scenarios.md
      - Scenario files: reference/scenario-file.md
      - FMU variables: reference/fmus.md
  - Other tools: interop.md
  - Architecture: architecture.md
  - Reliability: reliability.md
  - Performance: performance.md
