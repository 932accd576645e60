# One software environment for every rule (the same pins as requirements.txt), for
# `snakemake --software-deployment-method conda`; the README's setup script builds the same in .venv.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../../requirements.txt
