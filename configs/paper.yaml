# The GALA paper's configuration of the reference latent-action model (Sections III–IV):
# every value the paper states, the rest gala's choice. docs/method.md lists the keys
# one by one (paper / this preset / gala-train's default). Use it as
#   gala-train configs/paper.yaml --dataset DATA --output RUN [--set model.uemr=false] ...
# The camera stream is the one gala-synth's layouts convert to; set data.camera for others.
seed: 1
device: auto
threads: 2
output: gala-run
data:
  interval: {unit: frames, min: 1, max: 15}
  num_points: 1024          # paper: N = 1024 points per cloud
  normalization: per_hand   # paper: start and goal share one centre and scale
  centre: centroid
  augment: {enabled: true, scale: [0.8, 1.2], max_rotation_deg: 30, translation: [0.1, 0.1, 0.1], shared: false}
  reverse_probability: 0.0
  duplicate_single_arm: true  # paper: single-arm data feed the same cloud to both branches
  camera: ego
  image_size: 64
  loader_threads: 2
  prefetch: 4
model:
  point_clouds: true
  encoder: {centroids: 64, neighbours: 32, width: 64}
  dim: 128
  heads: 4
  layers: 4
  latent_tokens: 4
  code_dim: 32
  codebook_size: 64
  ema_decay: 0.99
  ema_epsilon: 1.0e-5
  commitment: 0.25
  dead_code_threshold: 0.03
  restart_every: 25
  decoder_width: 128
  lambda_geometric: 1.0
  bidirectional: true       # paper: forward and backward transitions, shared encoder/codebook/decoder
  uemr: true                # paper: one bimanual latent, pair-consistent augmentation
  language_buckets: 1024    # paper: the encoder is conditioned on the instruction
  visual: {enabled: true, width: 32, latent_tokens: 4, code_dim: 32, codebook_size: 64}
train:
  steps: 3000
  batch_size: 32
  grad_accumulation: 1
  precision: fp32          # gala's choice (the paper states no precision); bf16 is meant for GPUs
  learning_rate: 0.001
  weight_decay: 0.0
  lr_schedule: cosine
  warmup_steps: 100
  min_learning_rate: 0.0001
  grad_clip: 1.0
  log_every: 50
  checkpoint_every: 500
