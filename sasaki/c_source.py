"""The contract between the C code generator and the runtime that compiles it.

``sasaki.derive.codegen`` writes generated C that the runtime
(:mod:`sasaki.backends.build`, :mod:`sasaki.backends.c_backend`) compiles and
loads; both sides import this module, and nothing else of each other.

* :data:`DEFAULT_CFLAGS`: the flags of every compile, recorded in the
  generated source's comment: ``-O2``, C99, strict IEEE (never
  ``-ffast-math``; ``-ffp-contract=off`` so that no FMA contraction changes
  the rounding), and no straight-line (SLP) vectorisation: packing the
  generated code's hundreds of scalar temporaries into vector lanes costs more
  shuffles and spills than it saves (the SE(3) cubic's rhs runs 12 % faster
  without it, the SO(3) systems' the same; ``benchmarks/bench_handwritten.py``).
  Vectorisation never changes a value here (no reassociation without
  ``-ffast-math``), so the flag changes speed only.
* Source digests: a generated C file contains the line
  ``#define SASAKI_SOURCE_SHA256 "<64 hex>"``; the digest is the sha256 of
  the file's text with those 64 characters replaced by :data:`HASH_PLACEHOLDER`
  (:func:`source_digest`).  The generator writes it (:func:`embed_digest`),
  the library returns it from ``<name>_source_sha256()``, and the loader
  refuses a library whose digest differs from its source's.
"""
from __future__ import annotations

import hashlib
import re

__all__ = ["DEFAULT_CFLAGS", "HASH_PLACEHOLDER", "source_digest", "embedded_digest", "embed_digest"]

DEFAULT_CFLAGS: tuple[str, ...] = (
    "-std=c99",
    "-O2",
    "-fPIC",
    "-shared",
    "-ffp-contract=off",
    "-fno-strict-aliasing",
    "-fno-tree-slp-vectorize",
)
HASH_PLACEHOLDER = "0" * 64
_DIGEST_RE = re.compile(r'#define SASAKI_SOURCE_SHA256 "([0-9a-f]{64})"')


def _digest_match(text: str) -> re.Match:
    m = _DIGEST_RE.search(text)
    if m is None:
        raise ValueError("source has no '#define SASAKI_SOURCE_SHA256' line")
    return m


def source_digest(text: str) -> str:
    """sha256 of a generated source with its embedded digest zeroed."""
    m = _digest_match(text)
    normal = text[: m.start(1)] + HASH_PLACEHOLDER + text[m.end(1) :]
    return hashlib.sha256(normal.encode()).hexdigest()


def embedded_digest(text: str) -> str:
    """The digest written into a generated source."""
    return _digest_match(text).group(1)


def embed_digest(text: str) -> str:
    """``text`` with :func:`source_digest` of it written into its digest line."""
    m = _digest_match(text)
    return text[: m.start(1)] + source_digest(text) + text[m.end(1) :]
