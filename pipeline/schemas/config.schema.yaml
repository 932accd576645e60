# JSON schema (YAML) for the pipeline config, with defaults. Validated at parse time by
# pipeline.core.config.validate_config: an unknown key or a wrong type fails before any job runs.
# Each top-level section belongs to one stage family (see docs/architecture.md section 2).
$schema: "https://json-schema.org/draft/2020-12/schema"
description: config of the thesis pipeline
type: object
additionalProperties: false
properties:
  seed:
    type: integer
    minimum: 0
    default: 20190101
    description: global seed; every stage derives its own from (seed, stage, shard)
  profile:
    type: string
    default: default
    description: name of the active profile (informational, recorded in outputs)
  resources_dir:
    type: string
    default: resources
    description: where the vendored real data lives (MNIST, animal silhouettes)

  # ------------------------------------------------------------------ Part I: shape datasets
  shapes:
    type: object
    additionalProperties: false
    default: {}
    properties:
      datasets:
        type: array
        items: {type: string, pattern: "^[a-z][a-z0-9_]*$"}
        default: [animals, mnist, mnist_rot, mnist_rbi, convex, objects]
        description: shape datasets that `all` prepares (built-in kinds or names under `custom`)
      image_size:
        type: integer
        minimum: 8
        maximum: 512
        default: 28
        description: side of the square images of the built-in datasets
      contact_sheet:
        type: integer
        minimum: 1
        default: 100
        description: images shown in each dataset's contact sheet
      sizes:
        type: object
        description: images per split for each built-in dataset (a cap; real data may have fewer)
        default: {}
        additionalProperties: false
        properties:
          animals: {$ref: "#/$defs/split_sizes", default: {train: 500, test: 500}}
          mnist: {$ref: "#/$defs/split_sizes", default: {train: 1000, test: 1000}}
          mnist_rot: {$ref: "#/$defs/split_sizes", default: {train: 1200, test: 2000}}
          mnist_rbi: {$ref: "#/$defs/split_sizes", default: {train: 1200, test: 2000}}
          convex: {$ref: "#/$defs/split_sizes", default: {train: 800, test: 2000}}
      custom:
        type: object
        default: {}
        description: user datasets, name -> a folder of images and a CSV of (file, label, split)
        additionalProperties:
          type: object
          additionalProperties: false
          required: [folder, csv]
          properties:
            folder: {type: string}
            csv: {type: string}
            size: {type: integer, minimum: 8, maximum: 512, default: 28}

  # ------------------------------------------------------------------ Part I: CHOP (Sections 3.1-3.3)
  chop:
    type: object
    additionalProperties: false
    default: {}
    description: CHOP vocabulary learning (thesis Sections 3.1-3.3, defaults from Section 3.4)
    properties:
      datasets:
        type: array
        items: {type: string, pattern: "^[a-z][a-z0-9_]*$"}
        default: [animals, mnist, mnist_rot, mnist_rbi, convex]
        description: shape datasets whose vocabulary `all` learns (only those also in shapes.datasets)
      theta: {type: integer, minimum: 1, maximum: 36, default: 6, description: "polarised filter pairs (3.3.1)"}
      filter_size: {type: integer, minimum: 3, default: 7, description: side of the derivative-of-Gaussian filters}
      filter_sigma: {type: number, exclusiveMinimum: 0, default: 1.0, description: their Gaussian sigma (pixels)}
      nms_radius: {type: number, minimum: 0, default: 1.0, description: "non-maxima suppression disk radius (pixels); 1 measured better than 2 for classification (docs/chop-eval.md: animals +8-11 points)"}
      threshold: {type: number, minimum: 0, maximum: 1, default: 0.15, description: "T as a fraction of the image's strongest response"}
      rad: {type: integer, minimum: 1, maximum: 30, default: 7, description: "receptive field radius (3.1), fixed per layer"}
      downsampling: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.5, description: "position scale per layer (3.3.6)"}
      c0: {type: integer, minimum: 1, maximum: 16, default: 10, description: "maximum modes per part pair (3.3.2)"}
      alpha: {type: number, exclusiveMinimum: 0, default: 1.0, description: "MCEC entropy order (1 = Shannon, Eq. 3.2; the public code used 2)"}
      bandwidth: {type: number, exclusiveMinimum: 0, default: 1.5, description: "MCEC Parzen window sigma (offset cells); 1.5 merges k-means clusters to about 5 modes per pair at layer 1 (1.0: about 9.6 of c0 = 10)"}
      beam: {type: integer, minimum: 1, default: 100, description: "beam width of Algorithm 3"}
      max_size: {type: integer, minimum: 2, maximum: 16, default: 10, description: "maxSize: most nodes in a part"}
      num_best: {type: integer, minimum: 0, default: 100, description: "numBest: candidates passed to selection (0 = the whole candidate list that compresses)"}
      min_support: {type: integer, minimum: 1, default: 2, description: fewest instances of a candidate}
      coverage: {type: number, minimum: 0, maximum: 1, default: 0.95, description: "Algorithm 4 stops at this covered fraction of layer-1 realisations"}
      selection_stop: {type: string, enum: [value, coverage], default: value, description: "value: Algorithm 4 also stops when no candidate compresses the pruned graph (value >= 1); coverage: only at the coverage target (step 5, 'until all training data is covered')"}
      selection: {type: string, enum: [mdl, frequency], default: mdl, description: "mdl: Algorithm 4's argmin of Eq. 3.5; frequency: the no-MDL ablation, the beam's candidates most frequent first until the coverage target (docs/chop-eval.md, 'Background parts on M-RBI')"}
      or_grouping: {type: boolean, default: false, description: "OR-node grouping (3.3.5); off as in 3.4"}
      or_threshold: {type: number, exclusiveMinimum: 0, default: 0.15, description: shape-context distance cutting the agglomerative tree}
      max_layers: {type: integer, minimum: 2, default: 10, description: safety cap on layers (the data normally stops earlier)}

  # ------------------------------------------------------------------ Part I: CHOP evaluation (Sections 3.4-3.5)
  chop_eval:
    type: object
    additionalProperties: false
    default: {}
    description: inference, retrieval, classification and growth experiments on learned CHOP vocabularies
    properties:
      infer_datasets:
        type: array
        items: {type: string, pattern: "^[a-z][a-z0-9_]*$"}
        default: [animals, mnist_rot, mnist_rbi, convex]
        description: datasets run through Algorithm 2 (train and test images); classify/retrieve use these
      retrieve_datasets:
        type: array
        items: {type: string, pattern: "^[a-z][a-z0-9_]*$"}
        default: [animals]
        description: datasets for the shape retrieval experiment of Section 3.4.5 (subset of infer_datasets)
      classify_datasets:
        type: array
        items: {type: string, pattern: "^[a-z][a-z0-9_]*$"}
        default: [animals, mnist_rot, mnist_rbi, convex]
        description: datasets for the classification experiments of Section 3.5 (subset of infer_datasets)
      timing_images:
        type: integer
        minimum: 0
        default: 50
        description: test images inferred one at a time (layer-1 extraction included) for the per-image timing
      use_objects:
        type: [boolean, "null"]
        default: null
        description: >-
          use the object silhouettes (results/shapes/objects/images.parquet) in the growth and OR experiments;
          null = whether `objects` is among shapes.datasets. Without them, classes/objects run on animals
          and views on in-plane rotations of one animal (a stand-in, labelled as such in the outputs)
      descriptor:
        type: object
        additionalProperties: false
        default: {}
        description: the eigenvalue shape descriptor of Section 3.4.5 (Eq. 3.6), used for retrieval
        properties:
          eigenvalues:
            type: integer
            minimum: 1
            default: 16
            description: eigenvalues kept per layer (largest magnitude first, zero-padded)
          layers:
            type: array
            items: {type: integer, minimum: 1}
            default: []
            description: vocabulary layers whose image graphs give descriptors (empty = every layer, concatenated)
      retrieve:
        type: object
        additionalProperties: false
        default: {}
        properties:
          top_k:
            type: integer
            minimum: 1
            default: 4
            description: Top-1..Top-k counts of Table 3.1
          bullseye_k:
            type: integer
            minimum: 1
            default: 5
            description: neighbours each query retrieves in the bullseye score of Table 3.2
          max_queries:
            type: integer
            minimum: 0
            default: 0
            description: test images used as the retrieval set (a seeded stratified sample; 0 = all)
          pyramid:
            type: object
            additionalProperties: false
            default: {}
            description: the Section 3.5 pyramid descriptor as a second retrieval row (one fixed setting; no labels to cross-validate on)
            properties:
              frames:
                type: array
                minItems: 1
                items: {type: string, enum: [raw, translation, scale, rotation]}
                default: [raw]
                description: invariance frames of the descriptor (pipeline.experiments.descriptor)
              grid:
                type: array
                minItems: 1
                items: {type: integer, minimum: 1, maximum: 8}
                default: [1, 2, 4, 7]
                description: spatial pyramid levels
              upper_weight: {type: number, minimum: 0, default: 0.5, description: weight of the blocks of layers above 2}
      classify:
        type: object
        additionalProperties: false
        default: {}
        description: repeated seeded splits of Tables 3.4-3.5, the same for CHOP and every baseline
        properties:
          repeats:
            type: integer
            minimum: 1
            default: 5
            description: seeded splits (the thesis used 10)
          train_fraction:
            type: number
            exclusiveMinimum: 0
            maximum: 1
            default: 0.8
            description: stratified fraction of the train split each repeat fits on
          test_fraction:
            type: number
            exclusiveMinimum: 0
            maximum: 1
            default: 0.8
            description: stratified fraction of the test split each repeat scores
          classifier:
            type: string
            enum: [linear_svm, logreg, rbf_svm]
            default: linear_svm
            description: scikit-learn classifier on CHOP features (linear_svm = the HOG baseline's classifier)
          C:
            oneOf:
              - {type: number, exclusiveMinimum: 0}
              - {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0}}
            default: [0.01, 0.1, 1.0]
            description: >-
              regularisation of the CHOP classifier and of the HOG linear SVM; a list is searched by 3-fold
              cross-validation on each training split (never on the test split), for both alike
          pyramid:
            type: object
            additionalProperties: false
            default: {}
            description: >-
              the Section 3.5 descriptor (pipeline.experiments.descriptor): a bag of parts per (frame, layer,
              pyramid cell), square-rooted and L2-normalised per block; frames, grids and the upper-layer weight
              are chosen, with C, by 3-fold cross-validation inside each training split (never the test split)
            properties:
              frame_sets:
                type: array
                minItems: 1
                items:
                  type: array
                  minItems: 1
                  items:
                    type: string
                    enum: [raw, translation, scale, rotation, euclidean, preshape, partial, full]
                default: [[raw], [raw, rotation], [raw, scale, rotation]]
                description: >-
                  candidate sets of invariance frames (raw; translation; translation + scale; + rotation by the
                  Procrustes frame of the image's layer-1 configuration) and per-part shape spaces (euclidean,
                  preshape, partial, full: layers >= 2 in raw positions with soft counts exp(-d^2/s^2) of each
                  realisation's distance to its part's Procrustes mean shape, fitted on the training split), one
                  set chosen per training split
              grids:
                type: array
                minItems: 1
                items: {type: array, minItems: 1, items: {type: integer, minimum: 1, maximum: 8}}
                default: [[1, 2, 4, 7], [1, 2, 4, 7, 8]]
                description: >-
                  candidate spatial pyramids (g = g x g cells per level); the 8 x 8 level as a candidate: +0.5 on
                  mnist_rbi, +0.9 on mnist_rot (docs/chop-eval.md)
              upper_weights:
                type: array
                minItems: 1
                items: {type: number, minimum: 0}
                default: [0.5]
                description: candidate weights of the blocks of layers above 2 (layers 1-2 weigh 1)
              rotation_layers:
                type: array
                items: {type: integer, minimum: 1}
                default: [1]
                description: layers whose blocks enter the rotation frame (layer 1's orientation labels turn with it)
              box:
                type: number
                exclusiveMinimum: 0
                default: 2.0
                description: half-width, in RMS radii of the layer-1 configuration, of the scale and rotation frames
          hog_cell_sizes:
            type: array
            minItems: 1
            items: {type: integer, minimum: 2}
            default: [4, 7]
            description: HOG cell sizes tried by cross-validation on each training split (blocks 2 x 2 cells, stride 1 cell)
          hog_solver:
            type: string
            enum: [liblinear, sgd]
            default: liblinear
            description: >-
              the HOG baseline's linear SVM: liblinear = LinearSVC (squared hinge, to convergence; the default
              profile's), sgd = SGDClassifier (hinge loss, averaged, alpha = 1 / (C n_train)), linear in the
              training rows, for thesis-size splits (docs/chop-eval.md)
          cv_max_train:
            type: [integer, "null"]
            minimum: 30
            default: null
            description: "cross-validation (CHOP's settings, HOG's cell size, C, the kNN's k) on a stratified, seeded subsample of at most this many training images; the final model fits them all (null: all; the thesis-scale overlay)"
          methods:
            type: array
            items: {type: string, enum: [chop, pixels_knn, hog_svm, cnn]}
            default: [chop, pixels_knn, hog_svm, cnn]
            description: methods compared on every split
          knn_k:
            oneOf:
              - {type: integer, minimum: 1}
              - {type: array, minItems: 1, items: {type: integer, minimum: 1}}
            default: [1, 3, 5, 7]
            description: neighbours of the raw-pixel kNN baseline; a list is chosen by 3-fold cross-validation on each training split
          hog:
            type: object
            additionalProperties: false
            default: {}
            description: every cv2.HOGDescriptor argument (4.x and 5.x defaults differ; chop-notes.md)
            properties:
              win_size: {type: integer, minimum: 8, default: 28, description: window side (the image is resized to it)}
              block_size: {type: integer, minimum: 2, default: 14, description: block side in pixels}
              block_stride: {type: integer, minimum: 1, default: 7, description: block stride in pixels}
              cell_size: {type: integer, minimum: 1, default: 7, description: cell side in pixels}
              nbins: {type: integer, minimum: 1, default: 9, description: orientation bins}
              deriv_aperture: {type: integer, default: 1, description: derivAperture}
              win_sigma: {type: number, default: -1.0, description: "winSigma (-1: blockSize / 8)"}
              histogram_norm_type: {type: integer, default: 0, description: "0 = L2Hys"}
              l2_hys_threshold: {type: number, default: 0.2, description: L2-Hys clipping}
              gamma_correction: {type: boolean, default: false, description: gammaCorrection}
              nlevels: {type: integer, minimum: 1, default: 64, description: detection pyramid levels}
              signed_gradient: {type: boolean, default: false, description: signedGradient}
          cnn:
            type: object
            additionalProperties: false
            default: {}
            description: the small PyTorch CNN baseline (CPU)
            properties:
              channels: {type: array, items: {type: integer, minimum: 1}, default: [16, 32], description: conv widths}
              hidden: {type: integer, minimum: 1, default: 64, description: fully connected width}
              epochs: {type: integer, minimum: 1, default: 60, description: most training epochs (early stopping ends sooner)}
              val_fraction: {type: number, minimum: 0, maximum: 0.5, default: 0.1, description: "stratified validation share carved from the training images for early stopping (0 = train all epochs)"}
              patience: {type: integer, minimum: 0, default: 6, description: "epochs without a better validation accuracy before stopping (0 = never stop early)"}
              batch_size: {type: integer, minimum: 1, default: 64, description: minibatch size}
              lr: {type: number, exclusiveMinimum: 0, default: 0.002, description: Adam learning rate}
              weight_decay: {type: number, minimum: 0, default: 0.0001, description: Adam weight decay}
      growth:
        type: object
        additionalProperties: false
        default: {}
        description: vocabulary growth of Sections 3.4.1-3.4.3 (Figures 3.10-3.12)
        properties:
          experiments:
            type: array
            items: {type: string, enum: [classes, objects, views]}
            default: [classes, objects, views]
            description: growth experiments that `all` builds
          units:
            type: array
            items: {type: integer, minimum: 1}
            default: [1, 2, 3, 5, 8, 10]
            description: numbers of classes / objects / views (capped at what the data has; the thesis went to 30)
          images_per_class:
            type: integer
            minimum: 1
            default: 5
            description: training shapes per class in the classes experiment (3.4.1 used 5)
          test_images:
            type: integer
            minimum: 1
            default: 50
            description: test images per point whose mean inference time is reported
          top_parts:
            type: integer
            minimum: 1
            default: 10
            description: the MDL value reported is the mean over this many best parts (3.4.1)
          object_class:
            type: string
            default: mug
            description: the class of the objects experiment (object silhouettes) and of the views experiment
          animal_class:
            type: string
            default: cat
            description: the class used instead while object silhouettes are not used
      or_ablation:
        type: object
        additionalProperties: false
        default: {}
        description: Section 3.4.4, top-1/top-5 from the class of the top-layer nodes, OR grouping off vs on
        properties:
          top: {type: array, items: {type: integer, minimum: 1}, default: [1, 5], description: top-k accuracies}
          train_images:
            type: integer
            minimum: 1
            default: 500
            description: training images (stratified) each vocabulary learns from
          test_images: {type: integer, minimum: 1, default: 500, description: test images scored}
      hybrid:
        type: object
        additionalProperties: false
        default: {}
        description: >-
          the hybrid of Section 6.3 (pipeline.experiments.hybrid): a CNN whose conv1 holds CHOP's layer-1 filters and
          conv2 its layer-2 parts rendered as kernels, against the same CNN from a random start (docs/chop-eval.md)
        properties:
          datasets:
            type: array
            items: {type: string, pattern: "^[a-z][a-z0-9_]*$"}
            default: [mnist_rot, animals]
            description: datasets with a learned vocabulary to run it on (others are skipped)
          starts:
            type: array
            minItems: 1
            items: {type: string, enum: [chop, chop_layer1, random]}
            default: [chop, random]
            description: "the starts trained per seed: chop (conv1 and conv2 from CHOP), random, chop_layer1 (conv1 from CHOP, conv2 random: the ablation of which layer helps)"
          seeds: {type: array, minItems: 1, items: {type: integer, minimum: 0}, default: [0, 1, 2], description: "training seeds; each trains both starts (same random weights elsewhere, same batches)"}
          epochs: {type: integer, minimum: 1, default: 20, description: epochs of every run (no early stop; the whole validation curve is the measurement)}
          target_accuracy:
            type: number
            exclusiveMinimum: 0
            maximum: 1
            default: 0.6
            description: >-
              validation accuracy whose first epoch is reported as the convergence time; fixed before the 3-seed runs
              near what the random start reached within the epochs on both datasets in a one-seed trial (0.58 by
              epoch 4 on mnist_rot, 0.61 by epoch 7 on animals), so both starts are likely to have an epoch to report
          channels: {type: integer, minimum: 1, default: 32, description: "conv2 width; the best min(channels, layer-2 parts) parts fill it, the rest start random"}
          kernel: {type: integer, enum: [3, 5, 7, 9, 11], default: 7, description: "conv2 kernel side (odd); layer-2 offsets (rad 7 pixels) halved by the pool fit in 7"}
          bump_sigma: {type: number, exclusiveMinimum: 0, default: 0.5, description: "added to each sub-part Gaussian's (halved) mode deviation, in conv2 cells"}
          hidden: {type: integer, minimum: 1, default: 64, description: fully connected width}
          batch_size: {type: integer, minimum: 1, default: 64, description: minibatch size}
          lr: {type: number, exclusiveMinimum: 0, default: 0.002, description: Adam learning rate (the small CNN's)}
          weight_decay: {type: number, minimum: 0, default: 0.0001, description: Adam weight decay}
          val_fraction: {type: number, exclusiveMinimum: 0, maximum: 0.5, default: 0.2, description: stratified validation share of the train split (per seed)}
      inspect:
        type: object
        additionalProperties: false
        default: {}
        description: the picture of a test image's top-layer realisations projected onto layer 1
        properties:
          dataset: {type: string, default: animals, description: dataset of the inspection picture}
          images: {type: integer, minimum: 1, default: 4, description: first test images drawn}

  # ------------------------------------------------------------------ Part II: objects (Section 5.4)
  objects:
    type: object
    additionalProperties: false
    default: {}
    description: the 20-class object set of Section 5.4 and its convex decomposition (docs/objects.md)
    properties:
      counts:
        type: object
        additionalProperties: false
        default: {}
        description: >-
          procedural objects per class (Section 5.4: 1 to 25 per class, 294 in all for the thesis profile; the
          default profile keeps the proportions at about a third); 0 leaves a class out
        properties:
          bottle: {type: integer, minimum: 0, default: 9}
          bowl: {type: integer, minimum: 0, default: 7}
          can: {type: integer, minimum: 0, default: 7}
          box: {type: integer, minimum: 0, default: 8}
          cup: {type: integer, minimum: 0, default: 6}
          mug: {type: integer, minimum: 0, default: 10}
          pan: {type: integer, minimum: 0, default: 5}
          shaker: {type: integer, minimum: 0, default: 5}
          plate: {type: integer, minimum: 0, default: 6}
          fork: {type: integer, minimum: 0, default: 5}
          spoon: {type: integer, minimum: 0, default: 6}
          spatula: {type: integer, minimum: 0, default: 4}
          knife: {type: integer, minimum: 0, default: 5}
          teapot: {type: integer, minimum: 0, default: 4}
          teacup: {type: integer, minimum: 0, default: 5}
          ball: {type: integer, minimum: 0, default: 4}
          dustpan: {type: integer, minimum: 0, default: 1}
          scissors: {type: integer, minimum: 0, default: 3}
          funnel: {type: integer, minimum: 0, default: 3}
          jug: {type: integer, minimum: 0, default: 5}
      test_fraction:
        type: number
        minimum: 0
        maximum: 0.5
        default: 0.14966
        description: >-
          share of the objects held out for testing (44/294 in Section 5.4), apportioned over the classes that
          have at least 2 objects, each keeping at least one for training
      max_extent:
        type: number
        exclusiveMinimum: 0
        default: 0.225
        description: largest extent of an object at reference size, m (x 1.1 scene scale stays within 0.25 m)
      external:
        type: object
        additionalProperties: false
        default: {}
        description: user meshes imported through the same stages (a folder of OBJ/STL and a CSV file,class,split)
        properties:
          folder: {type: [string, "null"], default: null, description: folder of the mesh files}
          csv: {type: [string, "null"], default: null, description: "CSV with columns file, class, split (optional scale)"}
          contact_tolerance: {type: number, minimum: 0, maximum: 0.1, default: 0.01, description: "pieces of a mesh whose surfaces lie within this share of its largest extent (1 mm on 100 mm) are one object, welded by a solid remesh; farther apart they are a rejection naming the gap (docs/robustness.md)"}
          max_volume_change: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.3, description: "a remesh that changes the volume by more than this share is a rejection with the change (docs/robustness.md)"}
      coacd:
        type: object
        additionalProperties: false
        default: {}
        description: CoACD parameters (coacd.run_coacd); the thesis profile uses CoACD's own defaults
        properties:
          threshold: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.08, description: concavity threshold (CoACD default 0.05)}
          max_convex_hull: {type: integer, minimum: -1, default: 120, description: "most parts per object (-1: no limit; the thesis saw 2-120)"}
          preprocess_mode: {type: string, enum: [auto, "on", "off"], default: "off", description: "manifold pre-processing (off: every mesh here is checked watertight; auto crashed CoACD on a funnel)"}
          preprocess_resolution: {type: integer, minimum: 10, default: 50, description: voxel resolution of the pre-processing}
          resolution: {type: integer, minimum: 100, default: 1000, description: surface samples for the concavity (CoACD default 2000)}
          mcts_nodes: {type: integer, minimum: 1, default: 12, description: MCTS child nodes (CoACD default 20)}
          mcts_iterations: {type: integer, minimum: 1, default: 60, description: MCTS iterations (CoACD default 150)}
          mcts_max_depth: {type: integer, minimum: 1, default: 2, description: MCTS search depth (CoACD default 3)}
          merge: {type: boolean, default: true, description: merge parts where the concavity allows (fewer parts)}
          seed: {type: integer, minimum: 0, default: 0, description: CoACD's random seed}
      silhouettes:
        type: object
        additionalProperties: false
        default: {}
        description: the `objects` shape dataset of Part I (silhouettes from many views, Sections 3.4.3-3.4.4)
        properties:
          size: {type: integer, minimum: 8, maximum: 512, default: 28, description: side of images.parquet}
          large_size: {type: integer, minimum: 8, maximum: 1024, default: 64, description: side of images_large.parquet}
          n_azimuth: {type: integer, minimum: 1, default: 12, description: evenly spaced turns about the vertical axis}
          elevations:
            type: array
            items: {type: number, minimum: -90, maximum: 90}
            default: [0, 30, 60]
            description: camera elevations, degrees; every object is seen at n_azimuth x len(elevations) views
      gallery_decompositions:
        type: integer
        minimum: 1
        default: 10
        description: objects shown in the decomposition gallery (Figure 5.10)

  # ------------------------------------------------------------------ Part II: simulation (Sections 5.3.3, 5.4)
  sim:
    type: object
    default: {}
    additionalProperties: false
    description: scenes, simulated depth views, candidate grasps and their rollouts (thesis 5.3.3, 5.4)
    properties:
      shards:
        type: object
        additionalProperties: false
        default: {}
        description: shards per split (each a Snakemake job of every per-scene stage)
        properties:
          train: {type: integer, minimum: 1, default: 4, description: training-split shards}
          test: {type: integer, minimum: 1, default: 2, description: test-split shards}
      scenes_per_shard: {type: integer, minimum: 1, default: 40, description: scenes in each shard}
      views_per_scene: {type: integer, minimum: 1, maximum: 100, default: 20, description: "camera views per scene (5.3.3 step 4: 20), one of them the reference view"}
      candidates_per_scene: {type: integer, minimum: 1, default: 10, description: "candidate grasps executed per scene (5.3.3: 10 per grasp type, up to 100)"}
      training_candidates_per_scene: {type: [integer, "null"], minimum: 1, default: null, description: "candidates executed per training scene, the evaluative networks' data (5.3.3 step 3: 10 per grasp type, 100); null = candidates_per_scene"}
      candidate_source:
        type: string
        enum: [gm, random]
        default: gm
        description: "where generate_grasps gets candidates: `gm` = the generative model of 5.2 (grasping.gm, the models of learn_generative), `random` = approach directions around the reference cloud (the random baseline)"
      threads: {type: integer, minimum: 1, default: 1, description: "threads of a rollout job (mujoco.rollout thread pool). 1: on 2 cores two 1-thread shards side by side executed 1.2 x the grasps per second of one 2-thread shard (the pool idles between scenes, docs/simulation.md)"}
      robot_view: {type: boolean, default: false, description: "render_views also renders the fixed robot camera (view -1)"}
      scenes:
        type: object
        additionalProperties: false
        default: {}
        description: the sampling ranges of 5.3.3 and 5.4
        properties:
          square: {type: number, exclusiveMinimum: 0, default: 0.10, description: "side of the centre square for object and look-at point, m (10 cm)"}
          scale: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 2, maxItems: 2, default: [0.9, 1.1], description: object scale factor range}
          friction: {type: array, items: {type: number, minimum: 0}, minItems: 2, maxItems: 2, default: [0.5, 1.0], description: object sliding friction range}
          elevation_deg: {type: array, items: {type: number}, minItems: 2, maxItems: 2, default: [30.0, 57.0], description: camera elevation range, degrees}
          distance: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 2, maxItems: 2, default: [0.45, 0.75], description: camera distance from the table centre, m}
      robot_camera:
        type: object
        additionalProperties: false
        default: {}
        description: the fixed camera of the real robot (red point of Figure 5.8), for the paired trial
        properties:
          azimuth: {type: number, default: 3.14159265, description: rad}
          elevation_deg: {type: number, default: 50.0, description: degrees}
          distance: {type: number, exclusiveMinimum: 0, default: 0.6, description: "m from the table centre; inside the training views' 0.45-0.75 m (5.3.3 step 2; Figure 5.8 draws the robot's camera among the sampled ones, which cover 'a much larger space'), at their middle, so the networks score the trial's candidates in a view like their training views (5.6; docs/trial.md, 'The robot camera'). Was 0.9 m, outside them"}
      camera:
        type: object
        additionalProperties: false
        default: {}
        description: the Carmine 1.09-like depth camera and the colourised image (5.3)
        properties:
          width: {type: integer, minimum: 16, default: 640, description: pixels}
          height: {type: integer, minimum: 16, default: 480, description: pixels}
          fovy_deg: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 180, default: 45.0, description: vertical field of view, degrees}
          backend: {type: string, enum: [auto, gl, ray], default: auto, description: "depth path: MuJoCo renderer (gl; MUJOCO_GL=egl or osmesa), mj_multiRay (ray), or gl when a GL backend loads (auto)"}
          gl: {type: string, enum: [egl, osmesa], default: egl, description: MUJOCO_GL for the gl path}
          image_size: {type: integer, minimum: 8, default: 224, description: side of the colourised image (5.3 224)}
          crop: {type: integer, minimum: 8, default: 460, description: side of the middle crop before resizing (5.3 460)}
          depth_range: {type: array, items: {type: number}, minItems: 2, maxItems: 2, default: [0.3, 1.2], description: depth mapped to the image's first channel, m}
          normal_neighbours: {type: integer, minimum: 3, default: 16, description: neighbours of the PCA normals of the object cloud}
          clouds: {type: string, enum: [reference, all], default: reference, description: which views keep their object point cloud in views.parquet}
      noise:
        type: object
        additionalProperties: false
        default: {}
        description: Kinect-style noise model and calibration shift (5.4, Figure 5.9); see pipeline/sim/depth_noise.py
        properties:
          enabled: {type: boolean, default: true, description: false = ideal sensor}
          baseline: {type: number, minimum: 0, default: 0.075, description: projector offset, m}
          disparity_step: {type: number, exclusiveMinimum: 0, default: 0.125, description: disparity quantum, pixels}
          sigma_base: {type: number, minimum: 0, default: 0.0012, description: "axial noise sigma(z) = base + quad (z - 0.4)^2, m"}
          sigma_quad: {type: number, minimum: 0, default: 0.0019, description: "axial noise quadratic term, 1/m"}
          grazing_start_deg: {type: number, default: 70.0, description: dropout probability starts rising at this incidence angle}
          grazing_full_deg: {type: number, default: 85.0, description: every pixel drops out beyond this angle}
          shadow: {type: boolean, default: true, description: projector shadow by a second ray cast}
          min_range: {type: number, minimum: 0, default: 0.35, description: nearest valid depth, m}
          max_range: {type: number, exclusiveMinimum: 0, default: 3.5, description: farthest valid depth, m}
          calibration_sigma: {type: number, minimum: 0, default: 0.004, description: "sigma of the per-cloud calibration shift, m (Figure 5.9: 0.4 cm)"}
      physics:
        type: object
        additionalProperties: false
        default: {}
        description: MuJoCo settings that made grasps hold (docs/architecture.md section 6.1)
        properties:
          timestep: {type: number, exclusiveMinimum: 0, default: 0.004, description: "s (4 ms: stable with these settings and twice as fast as 2 ms, docs/architecture.md section 6.1)"}
          impratio: {type: number, exclusiveMinimum: 0, default: 10.0, description: frictional-to-normal impedance ratio (10 stops soft-contact creep)}
          noslip_iterations: {type: integer, minimum: 0, default: 0, description: noslip solver iterations (0 = off)}
          iterations: {type: integer, minimum: 1, default: 50, description: main solver iterations}
          gain_scale: {type: number, exclusiveMinimum: 0, default: 5.0, description: actuator kp multiplier over the package's}
          hand_friction: {type: number, minimum: 0, default: 0.5, description: hand geoms' friction (contact takes the max, so the object's sample decides)}
      settle:
        type: object
        additionalProperties: false
        default: {}
        description: "sample_scenes drops each object onto its support until at rest, once; the scenes table stores the settled pose that views and rollouts use (pipeline.sim.scenes.Settle)"
        properties:
          min_s: {type: number, minimum: 0, default: 0.3, description: simulate at least this long, s}
          max_s: {type: number, exclusiveMinimum: 0, default: 3.0, description: "stop here even if still moving, s (the row records settled: false)"}
          speed: {type: number, exclusiveMinimum: 0, default: 0.002, description: "at rest below this speed, m/s (angular speed counted at 10 cm from the axis)"}
          still_s: {type: number, minimum: 0, default: 0.2, description: "... held for this long, s"}
      executor:
        type: object
        additionalProperties: false
        default: {}
        description: "phases of a grasp and the success criterion (5.3.3: lifted 1 m, held 2 s, a drop is a failure); pipeline.sim.rollout.Timing"
        properties:
          approach_s: {type: number, exclusiveMinimum: 0, default: 1.5, description: time to follow the 10 waypoints, s}
          close_s: {type: number, exclusiveMinimum: 0, default: 0.5, description: closing time, s}
          lift_s: {type: number, exclusiveMinimum: 0, default: 2.0, description: lifting time, s}
          hold_s: {type: number, exclusiveMinimum: 0, default: 2.0, description: "holding time, s (5.3.3: 2 s)"}
          lift_height: {type: number, exclusiveMinimum: 0, default: 1.0, description: "lift, m (5.3.3: 1 m)"}
          success_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.9, description: "success needs the object to have risen this fraction of the lift at the end of the lift and of the hold (0.9: a grip settles by millimetres; 10 cm is a slide)"}
          max_hold_slip: {type: number, exclusiveMinimum: 0, default: 0.03, description: "success needs the object within this distance, m, of its pose relative to the palm at the end of the lift, through the hold (a held object moves millimetres; 3 cm, a finger's width, is sliding out)"}
          min_hold_contact: {type: number, minimum: 0, maximum: 1, default: 1.0, description: "success needs hand-object contact in this share of the hold's steps (1: at every step)"}
          drop_z: {type: number, maximum: 0, default: -0.1, description: "an object whose frame falls below this height, m, left the table: outcome `dropped` (a floor 0.75 m down catches it)"}
          chunk: {type: integer, minimum: 1, default: 16, description: candidates per mujoco.rollout call}
          early_exit: {type: boolean, default: true, description: "end a grasp once its outcome is decided: the object still, out of the hand, below the success height after the closing, or a blow-up (pipeline.sim.early_exit); false runs every grasp its full length"}
          check_s: {type: number, exclusiveMinimum: 0, default: 0.25, description: "simulated seconds between early-exit checks, from the end of the closing"}
      random:
        type: object
        additionalProperties: false
        default: {}
        description: the random candidate source (pipeline/sim/candidates.py)
        properties:
          approach_distance: {type: number, exclusiveMinimum: 0, default: 0.15, description: length of the approach, m}
          direction_noise: {type: number, minimum: 0, default: 0.3, description: noise added to the surface normal before it becomes the approach direction}
          standoff: {type: array, items: {type: number}, minItems: 2, maxItems: 2, default: [0.0, 0.015], description: palm distance from the surface at the grip (power), m}
          grasp_types: {type: array, items: {type: string, enum: [power, pinch]}, minItems: 1, default: [power, pinch], description: preshapes drawn from}
      mcap:
        type: object
        additionalProperties: false
        default: {}
        description: trajectories written to rollouts/{split}/{shard}.mcap
        properties:
          grasps_per_shard: {type: integer, minimum: 0, default: 10, description: trajectories kept per shard (the first candidates of the first scenes)}
          rate_hz: {type: number, exclusiveMinimum: 0, default: 20.0, description: logging rate, Hz}
      figures:
        type: object
        additionalProperties: false
        default: {}
        description: pictures of render_views
        properties:
          examples: {type: integer, minimum: 1, default: 4, description: colourised images in the Figure 5.4-style picture}
  grasping:
    type: object
    default: {}
    additionalProperties: false
    description: "the generative grasp model GM (thesis 5.2): scripted demonstrations, the 70 (grasp, view) models, GM candidates and their evaluation (docs/demonstration.md, docs/generative.md)"
    properties:
      baseline: {type: boolean, default: true, description: "also generate and execute `random` candidates on the test scenes (results/grasping/baseline/), the comparison of evaluate_generative"}
      demo_backend: {type: string, enum: [ray, gl, auto], default: ray, description: "depth backend of the 7 demonstration views (ray casting needs no OpenGL; the noise draws do not depend on it)"}
      demo_check:
        type: object
        additionalProperties: false
        default: {}
        description: "the demonstrations re-executed under pose noise, as a user would check them (pipeline.grasping.evaluation.demo_check; docs/demonstration.md)"
        properties:
          trials: {type: integer, minimum: 1, default: 20, description: "noisy re-executions per demonstration (20: 90 % is 18 of them)"}
          pos_noise_m: {type: number, minimum: 0, default: 0.005, description: "object moved by U(-x, x) along each table axis, m (a re-placement by hand)"}
          yaw_noise_deg: {type: number, minimum: 0, default: 5.0, description: "object turned about the vertical by U(-x, x), deg"}
          target: {type: number, minimum: 0, maximum: 1, default: 0.9, description: "the success share a demonstration should reach (marked in the table)"}
          threads: {type: integer, minimum: 1, default: 2, description: "executor threads (mujoco.rollout)"}
      demonstrate:
        type: object
        additionalProperties: false
        default: {}
        description: "the scripted demonstrator (pipeline.grasping.generative.demonstration.DemoConfig; 5.2.5: one demonstration per grasp type, 7 views each)"
        properties:
          max_tries: {type: integer, default: 96, description: "executed grasps per type, over all its objects"}
          batch: {type: integer, default: 16, description: "grasps sampled and executed together (one `mujoco.rollout` call)"}
          objects_per_type: {type: integer, default: 3, description: "objects of suitable classes tried in turn (each gets max_tries / objects_per_type; a third for types with no robust grasp on two)"}
          max_draws: {type: integer, default: 8, description: "batches of draws per executed batch before giving up on an object (invalid proposals)"}
          max_slip_m: {type: number, default: 0.04, description: "a demonstration moves at most this far in the hand from the grip to the end of the hold, m"}
          max_slip_rad: {type: number, default: 0.8, description: "... and turns at most this much, rad"}
          good_score: {type: number, default: 4.0, description: "a batch whose best demonstration is at least this stable ends the search early (score below)"}
          slip_scale_m: {type: number, default: 0.01, description: "stability score = slip / slip_scale_m + rotation / slip_scale_rad"}
          slip_scale_rad: {type: number, default: 0.1, description: "rotation scale of the stability score, rad"}
          back: {type: number, default: 0.12, description: "approach length, m"}
          settle_s: {type: number, default: 1.5, description: "demonstration scenes settle this long, s (utensils leaning in their cup and balls take about 1 s)"}
          friction: {type: number, default: 0.75, description: "the middle of Section 5.4's [0.5, 1]"}
          views: {type: integer, default: 7, description: "views per demonstration (5.2.5: 7)"}
          view_distance: {type: number, default: 0.6, description: "m from the table centre (Section 5.3.3's camera distances are 0.45-0.75 m)"}
          view_elevations_deg: {type: array, items: {type: number}, default: [30.0, 43.5, 57.0], description: "cycled over the views (5.3.3: 30-57 deg)"}
          robust_trials: {type: integer, minimum: 0, default: 24, description: "re-placement trials of each tested grasp (pipeline.grasping.generative.demo_robustness; 0: the score alone picks)"}
          robust_need: {type: number, minimum: 0, maximum: 1, default: 1.0, description: "a grasp succeeding in this share of its re-placement trials is robust enough (preferred to any less robust one)"}
          robust_candidates: {type: integer, minimum: 1, default: 4, description: "the most stable qualifying grasps of a batch tested under re-placement"}
          robust_pos_noise_m: {type: number, minimum: 0, default: 0.005, description: "re-placement: the object moved by U(-x, x) along each table axis, m (as grasping.demo_check)"}
          robust_yaw_noise_deg: {type: number, minimum: 0, default: 5.0, description: "re-placement: the object turned about the vertical by U(-x, x), deg"}
          threads: {type: integer, default: 2, description: "executor threads of the demonstrator's rollouts (mujoco.rollout)"}
      gm:
        type: object
        additionalProperties: false
        default: {}
        description: "GM parameters (pipeline.grasping.generative.model.GMParams, named after spec/grasp-generator-notes.md; lengths in m, angles in rad unless _deg); the default profile scales generation down in config.yaml"
        properties:
          feature_radius: {type: number, default: 0.015, description: "normals and curvatures over 15 mm"}
          contact_delta: {type: number, default: 0.01, description: "delta: points within 1 cm of the link surface"}
          grip_relation: {type: string, enum: ["settled", "commanded"], default: "settled", description: "the wrist pose a demonstration's grip is learned at: settled = re-expressed on the object's settled pose, commanded = where the demonstrator put it (docs/generative.md)"}
          contact_lambda: {type: number, default: 50.0, description: "lambda: weight exp(-lambda d^2), d in m"}
          normal_filter_deg: {type: number, default: 90.0, description: "5.2.5: drop points whose normal does not face the link within this angle"}
          min_contact_points: {type: integer, default: 20, description: "a link's contact model needs this many points (notes 50; single views leave finger links 20-50, and 20 still gives a feature variance)"}
          feature_bandwidth_floor: {type: number, default: 4.0, description: "1/m; the prototype's floor so a single-shape model does not collapse"}
          feature_scott: {type: boolean, default: true, description: "bandwidth = std * n^(-1/6) (Scott, d = 2), floored"}
          config_kernels: {type: integer, default: 1000, description: "kernels spread along Eq. 5.5's gamma range [-beta, beta]"}
          config_beta: {type: number, default: 1.0, description: "Eq. 5.5: kernels over gamma in [-beta, beta], back along the approach and past the grip; 1 = the notes' [-1, 1]"}
          config_bandwidth: {type: number, default: 0.0157, description: "rad, finger joints only (0.9 deg)"}
          squeeze_rad: {type: number, default: 1.0, description: "closing targets: the grip configuration moved this far (rad) along each flexed joint's demonstrated closing direction, so the servos press (docs/generative.md)"}
          squeeze_min_travel: {type: number, minimum: 0, default: 0.02, description: "joints the demonstration moved less than this (rad) are not squeezed"}
          squeeze_joints: {type: string, enum: ["approach", "closing"], default: "approach", description: "which joints the closing squeezes: approach = every joint moved since the approach's start, closing = only those the demonstrator's closing moved (docs/generative.md)"}
          grip_waypoint: {type: string, default: "grip", description: "last waypoint's finger targets: grip = the grip configuration (the hand arrives shaped, then squeezes), approach = the demonstrated pre-grasp"}
          query_kernels: {type: integer, default: 5000, description: "query-density kernels per (model, link) drawn on the new cloud (Eq. 5.7; notes 5,000)"}
          match_proposals: {type: integer, default: 8, description: "kernels proposed per cloud point when matching features (see generation)"}
          match_cutoff: {type: number, default: 5.0, description: "feature distances beyond 5 bandwidths count as vanished weights"}
          match_retries: {type: integer, default: 100, description: "another cloud point when all feature weights vanish, at most this often ..."}
          bandwidth_doublings: {type: integer, default: 10, description: "... then double the feature bandwidth, at most this often"}
          spin_exponent: {type: number, default: 100.0, description: "spin s = pi exp(-100 ((k1 - k2) / k1)^2)"}
          flat_curvature: {type: number, default: 5.0, description: "1/m: |k| below this everywhere = flat patch, free spin (the prototype)"}
          position_bandwidth: {type: number, default: 0.005, description: "kernel position bandwidth, m (5 mm)"}
          orientation_concentration: {type: number, default: 200.0, description: "antipodal vMF-like on quaternions"}
          position_cutoff: {type: number, default: 0.025, description: "position cut-off of a kernel look-up, m (25 mm)"}
          orientation_cutoff_deg: {type: number, default: 58.0, description: "orientation cut-off of a kernel look-up, degrees"}
          density_neighbours: {type: integer, default: 8, description: "kernels summed per look-up: the k nearest in the pose metric (see generation)"}
          density_bound: {type: number, default: 4.0, description: "... within this pose-metric distance (exp(-8) of a kernel's peak)"}
          missing_contact_log: {type: number, default: -10.0, description: "log-density floor of a link that touches nothing ('missing contacts')"}
          contact_normalise: {type: string, enum: [sum, mean, gain], default: gain, description: "Eq. 5.8's contact term over a model's links: sum of log-densities (product of experts), their mean, or gain (each link relative to a missing contact, so more touching links rank higher; docs/generative.md)"}
          n_seeds: {type: integer, default: 100000, description: "seed grasps drawn per cloud (Eq. 5.8; notes 100,000)"}
          prune_fraction: {type: number, default: 0.1, description: "keep the top 10 %, twice (the thesis's two pruning stages)"}
          anneal_steps: {type: array, items: {type: integer}, default: [10, 60], description: "simulated-annealing steps after the first and after the second pruning (notes 30 + 470)"}
          temperature: {type: array, items: {type: number}, default: [1.0, 0.1], description: "annealing temperature, first and last step (linear)"}
          step_translation: {type: number, default: 0.002, description: "annealing translation step, m x temperature"}
          step_rotation_concentration: {type: number, default: 1000.0, description: "annealing rotation step concentration / temperature^2"}
          step_joints: {type: number, default: 0.0157, description: "x temperature (the configuration bandwidth)"}
          neighbour_refresh: {type: integer, default: 10, description: "steps between k-d tree look-ups of each candidate's nearest kernels"}
          neighbour_list: {type: integer, default: 8, description: "kernels kept per candidate and link between look-ups"}
          kernels: {type: string, enum: [jit, numpy], default: jit, description: "the objective's kernels: jit (compiled per candidate, pipeline.grasping.generative.jit) or numpy (the reference path; equal up to the last bits of float order)"}
          query_sampler: {type: string, enum: [compiled, stream], default: compiled, description: "Eq. 5.7's Monte Carlo draw of the query kernels: compiled (one numba pass per link, its generator seeded from the scene's stream) or stream (the loop over numpy's stream); the same distribution, different samples"}
          threads: {type: integer, default: 1, description: "objective evaluation threads of one generation; 1 in the DAG, whose jobs already fill the cores"}
          collision_exponent: {type: number, default: 100.0, description: "each penetration of depth d costs exp(exponent d) - 1 ..."}
          collision_weight: {type: number, default: 10.0, description: "... times this per hand sphere (about the cloud points a sphere cap covers)"}
          table_weight: {type: number, default: 10.0, description: "weight of the table penetration cost"}
          free_space_depth: {type: number, default: 0.015, description: "single view: more than 1.5 cm behind the visible surface is free"}
          collision_voxel: {type: number, default: 0.003, description: "voxel side of the collision distance field, m"}
          collision_margin: {type: number, default: 0.04, description: "distance field extends this far around the cloud (> any sphere radius)"}
          surface_lateral: {type: number, default: 0.004, description: "a voxel is 'behind' the surface only within this of a cloud point's normal"}
          sweep_fractions: {type: array, items: {type: number}, default: [0.25, 0.5, 1.0], description: "points back along the approach (1 = its start)"}
          sweep_inflation: {type: number, default: 0.005, description: "hand spheres grow by this x fraction further out"}
          sweep_weight_gain: {type: number, default: 1.0, description: "and weigh 1 + gain x fraction as much"}
          table_drop: {type: number, default: 0.02, description: "candidates whose hand dips this far below the table are dropped"}
          table_check: {type: string, enum: [grip, path], default: path, description: "path: also leave out of the selection every survivor whose hand (all collision spheres) comes below table_clearance at any waypoint or with the closing targets (5.5 ignores grasps that touch the table); grip: the objective's table term and table_drop only"}
          table_clearance: {type: number, default: 0.0, description: "m above the table top the whole hand path must keep (table_check: path)"}
          n_types: {type: integer, default: 10, description: "grasp types of the two-stage selection (5.2.5)"}
          global_fraction: {type: number, default: 0.5, description: "half globally from the top, half spread evenly over the grasp types"}

  evaluative:
    type: object
    default: {}
    additionalProperties: false
    description: "the evaluative networks EM1 and EM2 (thesis 5.3, 5.5): the grasp dataset, backbone pretraining, training, prediction and the simulated evaluation (Tables 5.3-5.4, Figure 5.12; docs/evaluative.md). Defaults are the thesis's networks; config.yaml scales them down"
    properties:
      models: {type: array, items: {type: string, enum: [em1, em2, eml]}, default: [em1, em2], description: "networks to train: em1 (VGG-16 based, 5.3.1, GEA1), em2 (ResNet-50 based, 5.3.2, GEA2), eml (beyond the thesis: the grasp-centred patch network EM-L, GEA-L; `patch`)"}
      seeds: {type: array, items: {type: integer, minimum: 0}, minItems: 1, uniqueItems: true, default: [0], description: "training seeds of each network (train and predict run per network and seed; pretraining once per network). The FIRST is the main run: its files are models/{model}.pt and predictions/{model}/, and Tables 5.3-5.4, top-grasp success, the trial and the report use it; the others (models/seeds/{seed}/, predictions/seeds/{seed}/) give the ranking diagnostics' and the simulated evaluation's mean and spread over seeds. Seed k draws from the stream (seed, train, model) for k = 0 (the stage's own stream, as before seeds were a list) and (seed, train, model, seed, k) otherwise"}
      init:
        type: string
        enum: [pretrain, imagenet, scratch]
        default: pretrain
        description: "backbone initialisation: `pretrain` (trained first on the pipeline's own colourised views to predict the object class, then frozen as the thesis froze ImageNet layers), `imagenet` (a torchvision-layout state dict file per model, `imagenet_weights`; nothing is downloaded), `scratch` (random, everything trained)"
      imagenet_weights:
        type: object
        default: {}
        additionalProperties: false
        description: "init imagenet: a torchvision-layout state dict file per model (vgg16 for em1, resnet50 for em2) that the user supplies"
        properties:
          em1: {type: string, default: "", description: "torchvision vgg16 state dict (.pth), loaded with weights_only=True"}
          em2: {type: string, default: "", description: "torchvision resnet50 state dict (.pth), loaded with weights_only=True"}
      width: {type: number, exclusiveMinimum: 0, default: 1.0, description: "channel and FC width multiplier of both networks (1 = the thesis's VGG-16 / ResNet-50 and FC-1024)"}
      image_size: {type: integer, minimum: 32, maximum: 224, default: 224, description: "side of the colourised image the networks see (5.3: 224); build_dataset stores the views at this size"}
      epochs: {type: integer, minimum: 1, default: 20, description: "training epochs (5.5: 20)"}
      batch_size: {type: integer, minimum: 1, default: 64, description: "grasps per training batch"}
      lr: {type: number, exclusiveMinimum: 0, default: 0.001, description: "Adam learning rate"}
      weight_decay: {type: number, minimum: 0, default: 0.0, description: "Adam weight decay"}
      patience: {type: integer, minimum: 1, default: 5, description: "early stopping: epochs without a better validation metric (`select_on`) before training stops (the best epoch's weights are kept)"}
      select_on:
        type: string
        enum: [scene_auc, loss]
        default: scene_auc
        description: "the training epoch whose weights are kept, and what early stopping follows: `scene_auc`, the validation part's mean within-scene AUC (Mann-Whitney, scenes with both outcomes; what GEA's re-ranking inside a scene and top-1 depend on, 5.5), or `loss`, the weighted validation cross-entropy (Eq. 5.9). The loss trained on is Eq. 5.9's either way; A/B in docs/evaluative.md"
      standardise_grasp:
        default: false
        description: "train: standardise the grasp vector's 270 waypoint numbers with the training rows' per-feature mean and std (one-hot type left 0/1), stored in the model file and applied on load (prediction, simulated evaluation, trial); false: the raw vector (camera-frame metres, quaternion, radians). A bool sets both networks; a mapping sets each ({em1: true, em2: false}; a network left out: false). Schema default false; config.yaml: EM1 true, EM2 false, from the paired A/B (3 seeds: EM1's within-scene AUC +0.035, EM2's AUC and top-1 lower; docs/evaluative.md, 'Grasp vector standardisation')"
        oneOf:
          - {type: boolean}
          - type: object
            additionalProperties: false
            properties:
              em1: {type: boolean}
              em2: {type: boolean}
              eml: {type: boolean}
      crop:
        type: object
        default: {}
        additionalProperties: false
        description: "the square of each stored view the networks see (build_dataset and the trial through one function, dataset.network_inputs; pipeline/grasping/evaluative/inputs.py): `centre`, the whole stored image (the render's middle `sim.camera.crop`, 5.3's 460 px), or `object`, `size_m` metres at the object's depth centred on the object's image centroid, the grasp vector's positions then taken about the point the crop's centre sees. Default centre: in the paired A/B (3 seeds) the object crop raised validation AUC but not test AUC or top-1 (docs/evaluative.md, 'The crop')"
        properties:
          mode: {type: string, enum: [centre, object], default: centre, description: "centre: the thesis's middle crop; object: a metric square centred on the object"}
          size_m: {type: number, exclusiveMinimum: 0, default: 0.18, description: "mode object: the crop side in metres at the object median depth (0.18: the median object spans 44 of 64 px, docs/evaluative.md)"}
      patch:
        type: object
        default: {}
        additionalProperties: false
        description: "EM-L's input (beyond the thesis, after Dex-Net 2.0's GQ-CNN): per grasp, the square of its stored view centred on the image of its contact centre (the grasp frame's origin, the palm centre, at the last waypoint), turned so the approach's image direction points along +column, `size_m` metres across at that point's depth, resampled to `size` px (build_dataset and the trial through one function, dataset.network_inputs; pipeline/grasping/evaluative/patches.py). EM-L trains from random weights (init scratch) on it and the grasp vector; docs/evaluative.md, 'EM-L'"
        properties:
          size_m: {type: number, exclusiveMinimum: 0, default: 0.18, description: "the patch side in metres at the contact centre's depth (0.18: tied with 0.12 on validation AUC over 3 seeds, fewer empty patches; docs/results/2026-12-eml.md)"}
          size: {type: integer, minimum: 32, maximum: 128, default: 32, description: "the patch side in pixels, EM-L's input (3 poolings; 32: 48 was 0.010 higher on validation AUC with one seed, at 2.25 x the training cost)"}
      val_fraction: {type: number, minimum: 0, maximum: 0.5, default: 0.1, description: "share of the training SCENES held out for validation (seeded; no scene on both sides)"}
      balance:
        type: string
        enum: [weight, subsample, none]
        default: weight
        description: "class balance of the training and validation parts (5.5: equal numbers of successes and failures): `weight` keeps every grasp and weighs the loss so both classes carry equal total weight; `subsample` draws the majority class down to the minority's count (the thesis's balanced set); `none`"
      score_view:
        type: string
        enum: [reference, assigned]
        default: reference
        description: "the view a test grasp is scored in: `reference`, its scene's reference view for every candidate (the paired trial's protocol, 5.6; inside a scene only the grasps then differ), or `assigned`, the view generate_grasps drew at random for it (the earlier protocol; docs/evaluative.md, the A/B)"
      train_views: {type: integer, minimum: 1, maximum: 20, default: 1, description: "views each training grasp of the train part is paired with (beyond the thesis, which pairs a grasp with its one assigned view, 5.3.3 step 5): its own and train_views - 1 other views of its scene, drawn without replacement (seeded), the grasp vector in that view's camera frame, the same label, each row 1 / train_views of the grasp's weight; val and test unchanged; EM-L keeps one view; needs the centre crop (pipeline/grasping/evaluative/multiview.py; docs/evaluative.md, 'Multi-view training pairs')"}
      threshold: {type: number, minimum: 0, maximum: 1, default: 0.5, description: "predicted success when p_success >= threshold (the 2-way softmax's argmax at 0.5; Tables 5.3-5.4)"}
      threads: {type: integer, minimum: 1, default: 1, description: "torch threads of the pretraining, training and prediction jobs (1 on a shared 2-core machine: two threads ran 2-10 x slower under load, docs/evaluative.md; Snakemake then runs EM1 and EM2 side by side)"}
      pretrain:
        type: object
        default: {}
        additionalProperties: false
        description: "init pretrain: the backbone classifier trained on the training split's views to predict the object class"
        properties:
          epochs: {type: integer, minimum: 1, default: 10, description: "pretraining epochs"}
          batch_size: {type: integer, minimum: 1, default: 64, description: "views per batch"}
          lr: {type: number, exclusiveMinimum: 0, default: 0.001, description: "Adam learning rate"}
          max_views: {type: integer, minimum: 0, default: 0, description: "a seeded draw of at most this many training views (0: all), so the CPU profiles pretrain in minutes"}
          task: {type: string, enum: [class, class_map], default: class, description: "what the backbone learns (pipeline.grasping.evaluative.pretraining): `class`, the object class through global pooling (features need not keep where the object is or how it lies); `class_map`, the class and, read from the whole feature map, the view's own depth / curvature image averaged over 8 x 8 cells (position and coarse shape). Paired A/B (3 seeds each for EM1 and EM2): docs/evaluative.md, 'The pretraining task'"}

  trial:
    type: object
    default: {}
    additionalProperties: false
    description: "the paired trial of thesis 5.6 (Table 5.5, Figure 5.14) and its McNemar tests (pipeline.grasping.evaluation.trial, pipeline.grasping.evaluation.mcnemar; docs/trial.md)"
    properties:
      objects:
        description: "the objects the trial's scenes use: a split of the catalogue (test: the held-out objects) or a list of object ids (an imported external set included)"
        default: test
        oneOf:
          - {type: string, enum: [test, train]}
          - {type: array, items: {type: string}, minItems: 1}
      methods:
        type: array
        items: {type: string, enum: [gm, gea1, gea2, geal, random]}
        default: [gm, gea1, gea2, random]
        description: "ranking methods (gm: likelihood; gea1/gea2/geal: EM1/EM2/EM-L predicted success, used only when the evaluative rules (train) are in the workflow and the network is in evaluative.models; random: a seeded shuffle)"
      shards: {type: integer, minimum: 1, default: 4, description: "trial shards (jobs; each samples its own scenes from seed stream paired_trial/<shard>)"}
      scenes_per_shard: {type: integer, minimum: 1, default: 24, description: "scenes per shard (default 4 x 24 = 96 > the 82 the thesis's effect needs for 80 % power, docs/trial.md)"}
      candidates_per_scene: {type: integer, minimum: 1, default: 50, description: "GM candidates each method ranks (5.3.3 step 3 for the robot: top 100 of each type = 1,000, profiles/thesis.yaml)"}
      threads: {type: integer, minimum: 1, default: 1, description: "executor threads of one shard job"}
      backend: {type: string, enum: [auto, gl, ray], default: ray, description: "depth path of the reference view"}
      mcap_rate_hz: {type: number, exclusiveMinimum: 0, default: 5.0, description: "trajectory samples per simulated second in paired/shards/<shard>.mcap (every executed grasp is written)"}
      executor:
        type: object
        additionalProperties: false
        default: {}
        description: "the robot's success criterion of 5.6 over sim.executor (same executor, these keys replaced)"
        properties:
          lift_s: {type: number, exclusiveMinimum: 0, default: 5.0, description: "5.6: lifted for 5 s"}
          hold_s: {type: number, exclusiveMinimum: 0, default: 5.0, description: "5.6: held for a further 5 s"}
      feasibility:
        type: object
        additionalProperties: false
        default: {}
        description: "the kinematic filter before execution (5.6: grasps not possible or safe for the robot are eliminated)"
        properties:
          table_clearance: {type: number, default: 0.0, description: "every hand collision sphere stays this far above the table top along the approach and at closing, m"}
          substeps: {type: integer, minimum: 0, default: 3, description: "interpolated poses checked between consecutive waypoints"}
          workspace:
            type: object
            additionalProperties: false
            default: {}
            description: "the arm's reach: every wrist position of the approach inside this box about the table centre, m"
            properties:
              lo: {type: array, items: {type: number}, minItems: 3, maxItems: 3, default: [-0.5, -0.5, 0.0], description: "x, y, z lower corner"}
              hi: {type: array, items: {type: number}, minItems: 3, maxItems: 3, default: [0.5, 0.5, 0.9], description: "x, y, z upper corner"}
      figure_scenes: {type: integer, minimum: 1, default: 6, description: "columns of the Figure 5.14 counterpart"}

$defs:
  split_sizes:
    type: object
    additionalProperties: false
    required: [train, test]
    properties:
      train: {type: integer, minimum: 1}
      test: {type: integer, minimum: 1}
