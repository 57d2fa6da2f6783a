# Same-budget comparison of the PPF encodings (docs/training.md, "Normals without a sensor"):
# network.ppf_encoding sign-free, trained from scratch for 400 steps on the same synthetic pairs
# (10-100 % overlap, data seed 21, the shared pair pool) as compare-ppf-signed.yaml.
#   riga train --config experiments/descriptor-variants/compare-ppf-sign-free.yaml
#   .venv/bin/python experiments/tools/node_hit_rate.py experiments/descriptor-variants/compare-ppf-sign-free.yaml runs/compare-ppf-sign-free/riga-final.safetensors --pairs 12
base: compare-ppf-signed.yaml   # everything not named below is as there
network: {ppf_encoding: sign-free}
run: {out_dir: runs/compare-ppf-sign-free}
