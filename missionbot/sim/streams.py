"""The simulator's random streams: one per subsystem, each a numpy SeedSequence child of the run's
seed keyed by the subsystem's name (the hub, the world, each sensor), so attaching or removing a
sensor or a fault never shifts another's draws. Draws come in batches from a numpy Generator."""
from __future__ import annotations

import zlib

import numpy as np

SIM_DOMAIN = 0x53494D  # "SIM": apart from the campaign's own spawned streams, whose keys are (0,), (1,), …
BATCH = 1024


def stream_seed(seed: int, name: str) -> np.random.SeedSequence:
    """The named subsystem's SeedSequence: the same for a name and seed whatever else exists."""
    return np.random.SeedSequence(seed, spawn_key=(SIM_DOMAIN, zlib.crc32(name.encode())))


class Noise:
    """The draws the simulated devices make (the calls of ``random.Random`` they use), from a
    numpy Generator in batches: a normal or a uniform is a list pop, not a Python-level sampler."""

    def __init__(self, seed_sequence: np.random.SeedSequence):
        self._gen = np.random.Generator(np.random.PCG64(seed_sequence))
        self._normals: list[float] = []
        self._uniforms: list[float] = []

    @classmethod
    def named(cls, seed: int, name: str) -> "Noise":
        return cls(stream_seed(seed, name))

    def gauss(self, mu: float = 0.0, sigma: float = 1.0) -> float:
        if not self._normals:
            self._normals = self._gen.standard_normal(BATCH).tolist()
        return mu + sigma * self._normals.pop()

    def random(self) -> float:
        """Uniform in [0, 1)."""
        if not self._uniforms:
            self._uniforms = self._gen.random(BATCH).tolist()
        return self._uniforms.pop()

    def uniform(self, a: float, b: float) -> float:
        return a + (b - a) * self.random()

    def randrange(self, n: int) -> int:
        """An integer in [0, n)."""
        return min(int(self.random() * n), n - 1)

    def choice(self, seq):
        return seq[self.randrange(len(seq))]
