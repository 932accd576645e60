"""The evaluative networks (thesis Section 5.3) and what they learn from (5.3.3, 5.5).

- `dataset`: the balanced training table of executed grasps, each in the camera frame of its view (5.5), and
  `network_inputs`, the one function that makes the networks' inputs for the dataset and the trial;
- `inputs`: the image crop (the thesis's middle crop, or a metric square centred on the object) and its origin;
- `networks`: EM1 (VGG-16 based, 5.3.1, Figure 5.5) and EM2 (ResNet-50 based, 5.3.2, Figure 5.6);
- `patches`, `local_net`: beyond the thesis, EM-L's grasp-centred patch and its network (after Dex-Net 2.0);
- `preprocessing`: the device, the networks' normalised image input, the frozen part's features per view;
- `model_files`: state dicts with metadata, sealed; a model file rebuilds its network;
- `training`: the Eq. 5.9 loss, the epoch loop with checkpoints (shared with pretraining), prediction;
- `pretraining`: the backbone pretraining of the `pretrain` initialisation.
"""
