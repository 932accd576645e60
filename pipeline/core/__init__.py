"""Infrastructure every stage of both parts shares (no thesis science of its own).

- `io`: atomic Parquet/JSON/figure/MCAP writing, seeds derived from (seed, stage, shard), the `Stage` bridge;
- `config`: validation of the config against workflow/schemas/config.schema.yaml, filling its defaults;
- `report`: the HTML report of every table and figure;
- `tables`: Markdown tables of results;
- `transforms`: quaternions, rotations and camera frames (Sections 5.3.3, 5.4).
"""
