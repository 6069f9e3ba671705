# A tiny reference latent-action run on the built-in example dataset (CPU, ~1 min), with
# the geometric and the visual branch (the example's camera frames are rendered clouds):
#   gala-make-example /tmp/gala-example --images
#   gala-train examples/train_tiny.yaml --dataset /tmp/gala-example --output /tmp/gala-run
# Every key is documented in docs/tools/gala-train.md.
seed: 1
device: cpu
threads: 2
output: gala-run
data:
  dataset: gala-example
  interval: {unit: frames, min: 2, max: 10}
  num_points: 128
  normalization: per_hand
  augment: {enabled: true, scale: [0.8, 1.2], max_rotation_deg: 30, translation: [0.1, 0.1, 0.1]}
  reverse_probability: 0.0
  duplicate_single_arm: true
  camera: synthetic_cam
  image_size: 48
  loader_threads: 1
  prefetch: 4
model:
  encoder: {centroids: 16, neighbours: 16, width: 32}
  dim: 32
  heads: 2
  layers: 1
  latent_tokens: 2
  code_dim: 16
  codebook_size: 32
  ema_decay: 0.95
  commitment: 0.25
  dead_code_threshold: 0.03
  restart_every: 20
  decoder_width: 32
  bidirectional: true
  uemr: true
  point_clouds: true
  visual: {enabled: true, width: 16, latent_tokens: 2, code_dim: 16, codebook_size: 32}
train:
  steps: 200
  batch_size: 16
  learning_rate: 0.002
  grad_clip: 1.0
  log_every: 20
  checkpoint_every: 100
