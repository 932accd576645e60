"""Part II's 3D object set (thesis Section 5.4, Table 5.1, Figures 5.7 and 5.10), procedural because the thesis's
294 models are not public.

- `classes`: the 20 classes, Table 5.1's weight ranges, the placement rule of each class;
- `primitives`: geometry the recipes share (solids of revolution, vessels, tubes, hulls, booleans, handles);
- `recipes`: the 20 class recipes and `generate` (one object from a class, a variant and a seed);
- `meshes`: the object frame, the checks every mesh passes, mesh files;
- `external`: a user's own meshes, repaired or rejected with a reason;
- `objectset`: ids, train/test split and seeds (`plan`), the catalogue `objects.parquet` (`make_objects`);
- `decompose`: CoACD convex parts and the standalone MuJoCo model of each object (Figure 5.10);
- `silhouettes`: the `objects` shape dataset of Part I (Sections 3.4.3-3.4.4);
- `gallery`: the pictures of Figures 5.7 and 5.10.
"""
