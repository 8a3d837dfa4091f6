"""Writes NOCS ground-truth result files for `sarnet dataset export --format nocs`.

Reads JSON lines (one image each: path, gt_class_ids, gt_bboxes, gt_RTs,
gt_handle_visibility) from the file named by the first argument and writes
each record as a pickle of numpy arrays at its path, the form that SPD's
`annotate_test_data` and DPDN's preprocessing load: int32 class ids and
boxes, float32 4x4 sRT matrices, int32 handle visibility. Each pickle is
written to a temporary name and renamed, so a file that exists is whole.

sarnet runs this itself (with $SARNET_PYTHON, else .venv/bin/python, else
python3); it needs numpy.
"""

import json
import os
import pickle
import sys

import numpy as np


def main(lines_path):
    count = 0
    with open(lines_path) as f:
        for line in f:
            if not line.strip():
                continue
            r = json.loads(line)
            out = {
                "gt_class_ids": np.asarray(r["gt_class_ids"], dtype=np.int32),
                "gt_bboxes": np.asarray(r["gt_bboxes"], dtype=np.int32).reshape(-1, 4),
                "gt_RTs": np.asarray(r["gt_RTs"], dtype=np.float32).reshape(-1, 4, 4),
                "gt_handle_visibility": np.asarray(r["gt_handle_visibility"], dtype=np.int32),
            }
            path = r["path"]
            os.makedirs(os.path.dirname(path), exist_ok=True)
            tmp = path + ".tmp-%d" % os.getpid()
            with open(tmp, "wb") as g:
                pickle.dump(out, g, protocol=2)
            os.replace(tmp, path)
            count += 1
    print(count)


if __name__ == "__main__":
    main(sys.argv[1])
