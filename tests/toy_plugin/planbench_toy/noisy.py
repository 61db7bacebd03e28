"""A plugin that prints when it is imported: its chatter must go to stderr, never into our output."""
import os

import planbench as pb

print("planbench_toy.noisy: imported (on stdout)")
os.write(1, b"planbench_toy.noisy: fd-level write at import\n")


@pb.hookimpl
def register_metrics(register):
    pass
