# Same-budget comparison of attention for the object preset (docs/training.md, "The coarse loss"):
# the shipped object weights trained on for the same steps on the same fresh synthetic object
# pairs (data seed 21), softmax coarse loss, K = 2 attention blocks with per-frame centring, grown from the K = 0 weights (zero-initialised, so step 0 equals them).
#   python -m riga.training.pool --config experiments/object-training/compare-object-k0-softmax.yaml   # optional: fill the shared pool ahead
#   riga train --config experiments/object-training/compare-object-k2c-softmax.yaml --init-weights src/riga/weights/riga-object.safetensors --max-steps 400
base: compare-object-k0-softmax.yaml   # everything not named below is as there
network: {num_blocks: 2, attention_centering: true}
run: {out_dir: runs/compare-object-k2c-softmax}
