# The user documentation: sh scripts/build_docs.sh (regenerates the reference pages, then
# mkdocs build --strict). Only what mkdocs itself ships: no theme or plugin packages.
site_name: flexarm
site_description: Symbolic code generation of models and controllers for planar flexible-link arms
docs_dir: docs
site_dir: build/site        # a plain `mkdocs build` writes here (git ignores build/)
strict: true
use_directory_urls: false

theme:
  name: readthedocs
  highlightjs: false      # no script from a CDN: the site works offline

# the generator of the reference pages lives beside them, but is not a page
exclude_docs: |
  gen_reference.py
  __pycache__/

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code

nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Physics: physics.md
  - Choosing a basis: basis.md
  - Controller laws: laws.md
  - Reference:
      - Spec language: spec.md
      - Scenario language: scenario.md
      - C API: c_api.md
  - Commands:
      - check: commands/check.md
      - generate: commands/generate.md
      - tune: commands/tune.md
      - simulate: commands/simulate.md
      - sweep: commands/sweep.md
      - verify: commands/verify.md
      - fmu: commands/fmu.md
      - schema: commands/schema.md
      - import-urdf: commands/import-urdf.md
      - identify: commands/identify.md
