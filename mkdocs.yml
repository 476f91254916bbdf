# The documentation site: the README as the home page, the reference pages of docs/, and the API
# reference built from the docstrings (numpydoc) by mkdocstrings' Python handler (griffe).
# Build: pip install -c constraints.txt -e '.[docs]' && mkdocs build --strict
# (CI and tests/test_api_docs.py build it with --strict: any warning fails).
site_name: regfb
site_description: Regional feedback task-space adaptive robot control (Li and Cheah, Automatica 2013), from a YAML spec to firmware
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - toc.follow
    - content.code.copy

hooks:
  - scripts/docs/mkdocs_hooks.py

# Formulas (docs/theory.md): marked by pymdownx.arithmatex, typeset by the MathJax copy the
# hook serves from assets/mathjax/ (no network needed to read the site).
extra_javascript:
  - assets/mathjax-config.js
  - assets/mathjax/tex-chtml.js

# Everything mkdocs can check is a warning, so --strict fails on it: a page of docs/ missing from
# the nav, a link to nothing or to a missing heading.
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

nav:
  - Overview: index.md
  - Spec reference: spec.md
  - Theory: theory.md
  - Tuning the gains: tuning.md
  - regfb tune, measured:
      - "Sec. 5.1 from the printed gains": tune/paper_5_1_printed/report.md
      - "Sec. 5.1 on the realistic plant (MuJoCo)": tune/paper_5_1_realistic_printed/report.md
      - "3-link camera arm": tune/arm3_camera/report.md
      - "2-link reach": tune/arm2_reach/report.md
  - The output folder: output.md
  - API reference:
      - api/index.md
      - "regfb_codegen": api/regfb_codegen.md
      - "regfb_codegen.spec": api/spec.md
      - "regfb_codegen.model": api/model.md
      - "regfb_codegen.run.simulation": api/simulation.md
      - "regfb_codegen.run.perturb": api/perturb.md
      - "regfb_codegen.run.firmware_loop": api/firmware_loop.md
      - "regfb_codegen.checks.lint": api/lint.md
      - "regfb_codegen.emit.codegen": api/codegen.md
      - "regfb_codegen.testing": api/testing.md

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - attr_list
  - md_in_html
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            extensions:
              - scripts/docs/griffe_rst.py:RstToMarkdown
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            members_order: source
            merge_init_into_class: true
            show_if_no_docstring: false
            heading_level: 2
