#!/usr/bin/env bash
# Regenerate the rule graph in README.md (a Mermaid flowchart GitHub renders) from the live DAG.
set -euo pipefail
cd "$(dirname "$0")/.."
graph=$(.venv/bin/snakemake --rulegraph mermaid-js --quiet all 2>/dev/null | sed -n '/^flowchart/,$p')
.venv/bin/python - "$graph" <<'PY'
import re, sys
from pathlib import Path
readme = Path("README.md")
block = "<!-- rulegraph:start (regenerate: bash scripts/rulegraph.sh) -->\n```mermaid\n" + sys.argv[1].strip() + "\n```\n<!-- rulegraph:end -->"
text = re.sub(r"<!-- rulegraph:start.*?<!-- rulegraph:end -->", lambda m: block, readme.read_text(), flags=re.S)
readme.write_text(text)
PY
echo "README.md rule graph updated"
