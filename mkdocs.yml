# The documentation site: docs/*.md and the API page generated from the numpydoc docstrings
# (docs/api.md). Build: pip install '.[docs]' && mkdocs build --strict (.ci/run does it).
site_name: pms
site_description: Powertrain mounting systems under quasi-static loads, cross-checked against MuJoCo
docs_dir: docs
theme:
  name: mkdocs
nav:
  - Python API: api.md
  - The method: method.md
  - Model files: model-format.md
  - Study files: study-format.md
  - The paper's example: example-shangguan2011.md
  - Vibration: vibration.md
validation:  # the pages link to the repository's files outside docs/ (README, models/, validation/)
  nav:
    omitted_files: warn
  links:
    not_found: info
    unrecognized_links: info
    absolute_links: info
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            preload_modules: [pms_analytic, pms_mujoco]
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 3
            members_order: source
            filters: ["!^_"]
