# The manual: `make docs` builds it strictly into site/ (open site/index.html).
# Every console and Python example in docs/ runs in `make test` (conftest.py, Sybil).
site_name: quatanim
site_description: Animation keyframes as quaternion curves; glTF, BVH and CSV in and out; compression within a world-space bound.
docs_dir: docs
site_dir: site
strict: true
# docs/griffe_roles.py is a build extension (below), not a page
exclude_docs: |
  *.py

theme:
  name: material
  font: false            # no web fonts fetched: the manual reads offline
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
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      primary: indigo
      toggle: {icon: material/brightness-4, name: Light mode}

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Commands:
      - resample: commands/resample.md
      - convert: commands/convert.md
      - inspect: commands/inspect.md
      - reduce: commands/reduce.md
      - check: commands/check.md
      - diff: commands/diff.md
      - compress: commands/compress.md
      - plot: commands/plot.md
  - Guides:
      - Compressing a library within a bound: guides/compress-library.md
      - Capture CSV and Motive: guides/capture-csv.md
      - Batch runs and Dask: guides/batch.md
      - Pictures: guides/pictures.md
      - Skinned meshes: guides/skin.md
      - USD: guides/usd.md
  - The math: math.md
  - Python API: python-api.md
  - Formats and conventions: formats.md
  - Exit statuses and messages: exit-status.md
  - Performance: performance.md

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/griffe_roles.py:SphinxRoles
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            members_order: source
            heading_level: 3
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: false

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - mkdocs-click
