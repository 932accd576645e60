#!/usr/bin/env bash
# Regenerate the rule graph in README.md (a Mermaid flowchart GitHub renders) from the live DAG.
set -euo pipefail
cd "$(dirname "$0")/.."
# From an empty folder: the graph of a fresh run, not of whatever checkpoints this checkout has finished.
empty=$(mktemp -d)
graph=$(.venv/bin/snakemake -s "$PWD/Snakefile" -d "$empty" --rulegraph mermaid-js --quiet all 2>/dev/null | sed -n '/^flowchart/,$p')
rm -rf "$empty"
.venv/bin/python - "$graph" <<'PY'
import re, sys
from pathlib import Path
readme = Path("README.md")
block = "<!-- rulegraph:start (regenerate: bash scripts/rulegraph.sh) -->\n```mermaid\n" + sys.argv[1].strip() + "\n```\n<!-- rulegraph:end -->"
text = re.sub(r"<!-- rulegraph:start.*?<!-- rulegraph:end -->", lambda m: block, readme.read_text(), flags=re.S)
readme.write_text(text)
PY
echo "README.md rule graph updated"
