# JSON schema (YAML) for the pipeline config, with defaults. Validated at parse time by
# pipeline.config.validate_config: an unknown key or a wrong type fails before any job runs.
# Each top-level section belongs to one stage family (see DESIGN.md section 2).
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
        default: [animals, mnist, mnist_rot, mnist_rbi, convex]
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

  # ------------------------------------------------------------------ Part I: CHOP (issues 3, 4)
  chop:
    type: object
    default: {}
    properties: {}

  # ------------------------------------------------------------------ Part I: CHOP evaluation (issue 4)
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
        description: the eigenvalue shape descriptor of Section 3.4.5 (Eq. 3.6)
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
            type: number
            exclusiveMinimum: 0
            default: 1.0
            description: regularisation of the CHOP classifier and of the HOG linear SVM
          methods:
            type: array
            items: {type: string, enum: [chop, pixels_knn, hog_svm, cnn]}
            default: [chop, pixels_knn, hog_svm, cnn]
            description: methods compared on every split
          knn_k:
            type: integer
            minimum: 1
            default: 1
            description: neighbours of the raw-pixel kNN baseline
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
              epochs: {type: integer, minimum: 1, default: 15, description: training epochs}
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
      inspect:
        type: object
        additionalProperties: false
        default: {}
        description: the picture of a test image's top-layer realisations projected onto layer 1
        properties:
          dataset: {type: string, default: animals, description: dataset of the inspection picture}
          images: {type: integer, minimum: 1, default: 4, description: first test images drawn}

  # ------------------------------------------------------------------ Part II: objects (issue 5)
  objects:
    type: object
    default: {}
    properties: {}

  # ------------------------------------------------------------------ Part II: simulation (issue 6)
  sim:
    type: object
    default: {}
    properties: {}

$defs:
  split_sizes:
    type: object
    additionalProperties: false
    required: [train, test]
    properties:
      train: {type: integer, minimum: 1}
      test: {type: integer, minimum: 1}
