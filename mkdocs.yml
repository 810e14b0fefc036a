site_name: phaforce-bench
site_description: A robosuite benchmark for force-aware, contact-rich manipulation, reproducing the PhaForce study in simulation
docs_dir: docs
theme:
  name: readthedocs
# `mkdocs build --strict` (CI) fails on any warning: a page missing from the nav, a nav entry or a link
# to a page that does not exist, an anchor that no heading defines.
strict: true
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
    absolute_links: info   # the hook's rewritten links to repository files (without repo_blob_url)
# Links to repository files outside docs/ (../results/..., ../../phaforce_bench/...): checked and rewritten by the hook.
hooks:
  - docs/hooks/repo_links.py
exclude_docs: |
  hooks/
markdown_extensions:
  - tables
  - toc:
      permalink: true
# extra:
#   repo_blob_url: https://github.com/OWNER/phaforce-bench/blob/main   # where links to repository files point
nav:
  - Home: index.md
  - Getting started: getting_started.md
  - Tasks:
      - tasks/index.md
      - Charger: tasks/charger.md
      - USB: tasks/usb.md
      - Drawer: tasks/drawer.md
      - Wipe-ID: tasks/wipe-id.md
      - Wipe-OOD: tasks/wipe-ood.md
  - Methods:
      - methods/index.md
      - DP: methods/dp.md
      - DP (force-concat): methods/dp_force.md
      - RDP: methods/rdp.md
      - PhaForce: methods/phaforce.md
  - Evaluation protocol: protocol.md
  - Running a study: running_a_study.md
  - Results: results.md
  - Adding a task: adding_a_task.md
  - Adding a method: adding_a_method.md
  - Architecture: architecture.md
  - Performance: performance.md
  - Notebook:
      - notebook/index.md
      - The foundation: notebook/foundation_and_tasks.md
      - The learning study: notebook/learning_study.md
      - PhaForce and RDP: notebook/phaforce_and_rdp.md
      - The runner: notebook/runner.md
      - Protocol v3: notebook/protocol_v3.md
      - The wiping study: notebook/wiping_study.md
      - Speed and scale: notebook/speed_and_scale.md
      - Reading the RDP reference: notebook/rdp_reference.md
