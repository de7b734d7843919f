"""The comparison targets shared by direct_transcription.py and resimulate.py: random ones
(uniform in the default map's box [-2π, 2π]², rounded to 6 decimals) and named ones."""
import math
import random


def random_targets(count, seed):
    """`count` targets from `seed`, uniform in [-2π, 2π]², rounded to 6 decimals."""
    rng = random.Random(seed)
    e = 2.0 * math.pi
    return [(round(rng.uniform(-e, e), 6), round(rng.uniform(-e, e), 6)) for _ in range(count)]


def cases(random_specs, target_specs, seed):
    """(l, target) pairs from `L=COUNT` random specs, then `L:PHI1,PHI2` named ones."""
    out = []
    for spec in random_specs:
        l, count = spec.split("=")
        out += [(float(l), tg) for tg in random_targets(int(count), seed)]
    for spec in target_specs:
        l, tg = spec.split(":")
        out.append((float(l), tuple(float(x) for x in tg.split(","))))
    return out
