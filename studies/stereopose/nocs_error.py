"""NOCS error of a checkpoint on a held-out shard directory (front and back, both views).

    python -m studies.stereopose.nocs_error --checkpoint DIR --data DIR [--out FILE.json]

For every sample, M mask pixels per view are drawn (seeded, no augmentation) and the predicted
NOCS compared with the stored maps there. Reported per map ('left_front', ...): `l1` = mean over
pixels of the L1 norm of the error (sum over x, y, z; the training loss), `mae` = mean absolute
error per coordinate, `l2` = mean Euclidean error; overall and per category; means over samples.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from perception.stereopose.checkpoint import load_model
from perception.stereopose.evaluate_nocs import evaluate_directory
from perception.training.device import resolve_device


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", required=True, help="checkpoint directory (model.pt + config.json)")
    parser.add_argument("--data", required=True, help="held-out shard directory (manifest.json)")
    parser.add_argument("--out", default=None, help="JSON file to write (default: CHECKPOINT/nocs_eval.json)")
    parser.add_argument("--batch-size", type=int, default=16)
    parser.add_argument("--max-samples", type=int, default=None)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--device", default="auto")
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    device = resolve_device(args.device)
    model = load_model(args.checkpoint, device)
    result = evaluate_directory(model, args.data, device, args.batch_size, args.seed, args.max_samples)
    result["checkpoint"] = str(args.checkpoint)
    out = Path(args.out) if args.out else Path(args.checkpoint) / "nocs_eval.json"
    out.write_text(json.dumps(result, indent=2))
    print(f"{result['samples']} samples from {args.data}")
    for key, entry in result["maps"].items():
        print(f"  {key:12s} L1 {entry['l1']:.4f}  MAE {entry['mae']:.4f}  L2 {entry['l2']:.4f}")
    print(f"wrote {out}")
    return result


if __name__ == "__main__":
    main()
