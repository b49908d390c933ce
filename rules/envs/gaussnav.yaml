# The software every rule runs with, for `snakemake --sdm conda`. The default route is the
# project venv that `make run` / `make test` create (README); this file documents the same set.
# Users with habitat-sim add:  conda install -c aihabitat -c conda-forge habitat-sim=0.3.3 headless
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - torch==2.14.1
      - torchvision==0.29.1
      - -e ../..
