"""The ground floor: infrastructure every stage of both parts shares. It imports no domain package.

- `seeds`: seeds derived from (seed, stage, shard), config hashes;
- `atomic`: atomic writes (temp file, then rename), leftovers of killed jobs;
- `sealing`: SHA-256 seals inside every artifact, checked before anything is read;
- `formats`: Parquet with schema and metadata, npz, PyTorch, JSON, figures;
- `mcap`: MCAP logs and the Foxglove schemas the stages share;
- `stage`: logging, progress and `Stage`, the bridge from a Snakemake script;
- `config`: validation against pipeline/schemas/config.schema.yaml, filling defaults (each part adds its checks);
- `tables`: Markdown tables of results;
- `transforms`: quaternions, rotations and camera frames (Sections 5.3.3, 5.4);
- `masks`: bounding boxes of image masks (the depth sensor's windows, Section 5.4).
"""
