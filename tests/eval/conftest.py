"""Shared settings of the benchmark tests: a seconds-fast run, in code and on the command line."""


SMALL = dict(split="test", scenes=3, num_objects=(1, 2), image_size=(96, 72), spp=2, depth_sensor="heuristic",
             min_visible_pixels=20, qualitative=1)
CLI_SMALL = ["--scenes", "3", "--num-objects", "1", "2", "--image-size", "96", "72", "--spp", "2", "--sensor", "heuristic",
             "--min-pixels", "20", "--qualitative", "1"]


def records_content(records):
    """Records without wall-clock fields (latencies differ run to run)."""
    return [{k: v for k, v in r.items() if k not in ("latency_s", "scene_latency_s")} for r in records]
