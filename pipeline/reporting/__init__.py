"""The top floor: what reads every part's results, given their paths by the workflow (thesis Chapters 3 and 5, in
the thesis's order: Sections 3.4-3.5, 5.5-5.6).

- `report`: the HTML report and its summary of what reproduces, every table beside the thesis's;
- `thesis_values`: the thesis's published numbers, the one place for them (one data table through `table()`);
- `scale`: the thesis profile's projected cost from a finished run's benchmarks (docs/scale.md).
"""
