site_name: HFA SITL
site_description: >-
  A MAVLink flight-control emulator for a highly flexible aircraft, with a velocity hold that
  learns its optimal gain model-free (integral reinforcement learning).
docs_dir: docs
site_dir: site
# `make docs` builds with --strict: a broken link, a page missing from the nav or a stale
# generated page (the hook) fails the build.
strict: true
use_directory_urls: false

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - scheme: slate
      primary: indigo
      toggle:
        icon: material/brightness-4
        name: Light mode

extra_css:
  - stylesheets/extra.css

hooks:
  - docs/hooks/reference_pages.py

exclude_docs: |
  hooks/

validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Flying it: flying.md
  - How it is built: architecture.md
  - Learning:
      - learning/index.md
      - Algorithm 1 (full state): learning/algorithm1.md
      - Algorithm 2 (output feedback): learning/algorithm2.md
      - Noisy sensors: learning/noisy-sensors.md
      - Output error: learning/output-error.md
      - Adding a method: learning/adding-a-method.md
  - Theory:
      - IRL notes: theory/irl.md
      - The VFA model: theory/vfa-model.md
  - Hardware in the loop: hil.md
  - Containers and CI: containers.md
  - Benchmarks and studies: benchmarks.md
  - The report: report.md
  - Reference:
      - Parameters: reference/parameters.md
      - Bus contract: bus-contract.md
