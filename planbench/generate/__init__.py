"""Generated map families: random, maze and rooms maps with start/goal problems, deterministic from their keys.

A family is data, not files: the same keys give the same maps and problems bit for bit in any process
(numpy's PCG64 seeded from the keys), so a spec may name a family instead of shipping map files, and
``planbench generate`` writes one as Moving AI ``.map`` + ``.scen`` files to share it.
"""
from planbench.generate.family import KINDS, Family, GeneratedMap, generate_family
from planbench.generate.maps import maze_map, random_map, rooms_map
from planbench.generate.problems import bucket_of, pick_problems
from planbench.generate.write import write_family

__all__ = ["Family", "GeneratedMap", "KINDS", "bucket_of", "generate_family", "maze_map", "pick_problems", "random_map",
           "rooms_map", "write_family"]
