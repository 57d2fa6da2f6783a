"""Probe: can frozen node descriptors d~ tell which nodes lie in the overlap, and how much would
ranking node pairs with that knowledge raise the share of right pairs? (docs/training.md, "Overlap head")

    .venv/bin/python experiments/descriptor-variants/overlap_probe.py [N_TRAIN] [WEIGHTS]     # about 4 minutes on 2 cores

Describes N_TRAIN (150) training pairs of experiments/indoor-training/train-indoor-stage5.yaml (data seed 31, 10-100 %
overlap, from the pool when it holds them) with WEIGHTS (the shipped indoor file), fits a logistic
regression and a small MLP (scikit-learn) on [d~, the 8 smallest descriptor distances to the other
frame, the mean distance] -> "the node's vicinity overlaps the other frame", and reports on the
40 held-out pairs of experiments/indoor-training/compare-attention-k2c.yaml (10-100 % and 10-30 % overlap):
the ROC AUC, and the share of overlapping node pairs among the 128 closest (distance) and the 256
best hub-corrected pairs when the ranking adds w (log p_x + log p_y): w = 0 (none), the
ground-truth mask (oracle: the bound), and the fitted classifiers.
"""
import sys, time, warnings, tempfile
import numpy as np, torch
from riga.training.config import load_train_config
from riga.training.datasets import held_out_sets
from riga.training.trainer import Trainer
from riga.model.weights import load_weights
from riga.model.targets import node_overlap
from sklearn.linear_model import LogisticRegression
from sklearn.neural_network import MLPClassifier
from sklearn.metrics import roc_auc_score
warnings.simplefilter("ignore")
torch.set_num_threads(2)
NTRAIN = int(sys.argv[1]) if len(sys.argv) > 1 else 150
W = sys.argv[2] if len(sys.argv) > 2 else "src/riga/weights/riga-indoor.safetensors"

def feats(model, src, tgt, T, tc):
    r = node_overlap(src, tgt, T, tc.overlap_threshold).ratio
    with torch.no_grad():
        ds, dt = model.describe(src, tgt)
    D = torch.cdist(ds.node_proj, dt.node_proj).double().numpy()
    def side(d, Dm):
        s = np.sort(Dm, 1)[:, :8]
        return np.concatenate([d.node.double().numpy(), s, Dm.mean(1, keepdims=True)], 1)
    return side(ds, D), side(dt, D.T), r.max(1) > 0, r.max(0) > 0, D, r

def collect(trainer, split, n, tc):
    out = []
    for i in range(n):
        p = trainer.prepared_pair(split, i)
        out.append(feats(trainer.model, p.src, p.tgt, p.T, tc))
    return out

setup = load_train_config("experiments/indoor-training/train-indoor-stage5.yaml", [])
train_set, _ = held_out_sets(setup.data, 4, None)
setup_v = load_train_config("experiments/indoor-training/compare-attention-k2c.yaml", [])
with tempfile.TemporaryDirectory() as tmp:
    t0 = time.time()
    tr = Trainer(setup.config, train_set, None, out_dir=tmp, run=setup.run, data=setup.data)
    load_weights(tr.model, W, setup.config); tr.model.eval()
    tc = setup.config.training
    TR = collect(tr, "train", NTRAIN, tc)
    print("train feats", time.time() - t0, flush=True)
    VAL = {}
    for rng in (None, (0.1, 0.3)):
        _, vs = held_out_sets(setup_v.data, 40, rng)
        tv = Trainer(setup_v.config, train_set, vs, out_dir=tmp, run=setup_v.run, data=setup_v.data)
        load_weights(tv.model, W, setup_v.config); tv.model.eval()
        VAL[rng] = collect(tv, "val", 40, tc)
        tv.close()
    print("val feats", time.time() - t0, flush=True)
X = np.concatenate([np.concatenate([a[0], a[1]]) for a in TR]); y = np.concatenate([np.concatenate([a[2], a[3]]) for a in TR])
print("train nodes", X.shape, "positive share", y.mean())
mu, sd = X.mean(0), X.std(0) + 1e-9
models = {"logreg": LogisticRegression(C=0.1, max_iter=2000).fit((X - mu) / sd, y),
          "mlp": MLPClassifier((64,), alpha=1e-3, max_iter=300, early_stopping=True, random_state=0).fit((X - mu) / sd, y)}
for rng, V in VAL.items():
    Xv = np.concatenate([np.concatenate([a[0], a[1]]) for a in V]); yv = np.concatenate([np.concatenate([a[2], a[3]]) for a in V])
    print(f"\n== val {rng or '10-100 %'}: nodes {len(yv)}, in overlap {yv.mean():.3f}")
    for name, m in models.items():
        print(f"  AUC {name}: {roc_auc_score(yv, m.predict_proba((Xv - mu) / sd)[:, 1]):.3f}")
    # oracle and predicted reweighting of node-pair ranking
    for name in ["none", "oracle", "logreg", "mlp"]:
        for w in ([0.0] if name == "none" else ([1.0] if name == "oracle" else [0.05, 0.1, 0.2, 0.4])):
            tops, hubs = [], []
            for fx, fy, yx, yy, D, r in V:
                if name == "none":
                    lx = np.zeros(len(D)); ly = np.zeros(D.shape[1])
                elif name == "oracle":
                    lx = np.where(yx, 0, -10.0); ly = np.where(yy, 0, -10.0)
                else:
                    m = models[name]
                    lx = np.log(m.predict_proba((fx - mu) / sd)[:, 1] + 1e-6); ly = np.log(m.predict_proba((fy - mu) / sd)[:, 1] + 1e-6)
                S = -D + w * (lx[:, None] + ly[None, :])
                i, j = np.unravel_index(np.argsort(-S, axis=None)[:128], S.shape)
                tops.append((r[i, j] > 0).mean())
                rx = np.sort(D, 1)[:, :50].mean(1, keepdims=True); ry = np.sort(D, 0)[:50].mean(0, keepdims=True)
                H = rx + ry - 2 * D + 2 * w * (lx[:, None] + ly[None, :])
                i, j = np.unravel_index(np.argsort(-H, axis=None)[:256], H.shape)
                hubs.append((r[i, j] > 0).mean())
            print(f"  {name:7s} w={w:<5} top-128 dist {np.mean(tops):.3f}   top-256 hub {np.mean(hubs):.3f}")
