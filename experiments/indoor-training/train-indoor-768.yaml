# The recipe of riga-indoor-768 (its card: experiments/indoor-presets/riga-indoor-768.md): the shipped indoor
# file trained on at the 768 nodes experiments/indoor-presets/indoor-768.yaml reads it at; fresh pairs (data seed 71,
# 10-100 % overlap), lr 1.5e-4, softmax coarse loss + slack NLL. The shipped file is step 500
# (about 2.7 s a step on the 2-core CPU).
#   riga train --config experiments/indoor-training/train-indoor-768.yaml --init-weights src/riga/weights/riga-indoor.safetensors --max-steps 500
base: compare-attention-k2c-softmax.yaml
sampling: {num_nodes: 768}
training: {learning_rate: 1.5e-4}
data: {seed: 71}
# the second-pose choice indoor had when the file was trained (indoor now ships inliers+normals)
policies: {second_pose: {choice: inliers}}
run: {out_dir: runs/train-indoor-768, pool_dir: runs/pool768, checkpoint_every: 50}
