"""Caps on what a spec or a command line may ask for.

Every cap is checked before the work it bounds, so that no spec can make ``regfb`` hang or
exhaust memory: the spec caps in :func:`regfb_codegen.load.load_spec` (a located
``file:line: key.path: at most N ..., found M`` error, exit status 2), the command-line caps in
:mod:`regfb_codegen.cli`, the size of the built CasADi functions by :func:`check_model_size`
right after :func:`regfb_codegen.model.build.build`. The values come from measurements on a
2-core x86-64 machine (see ``docs/spec.md``, "Limits"); the table is repeated there.

======================== ============ =========================================================
cap                      value        what it bounds
======================== ============ =========================================================
MAX_FILE_BYTES           1,000,000    bytes of a spec file
MAX_YAML_NODES           100,000      YAML nodes, aliases expanded (an alias bomb)
MAX_YAML_NESTING         50           nesting depth of mappings and lists
MAX_EXPRESSION_LENGTH    2,000        characters of one expression
MAX_EXPRESSION_DEPTH     100          depth of the syntax tree of one expression
MAX_ABS_NUMBER           1e15         magnitude of every number of the spec
MAX_LINKS                10           robot.links (joints n)
MAX_FEATURE_POINTS       5            task.x.points (feature points m)
MAX_REGIONS              16           regions.reaching (external + internal), the internal
                                      x-regions of one feature point, the occlusions of a sensor
MAX_ORDER                64           every order: potential.order (N) and the superellipse
                                      orders of regions and sensors
MAX_SEED                 2**32 - 1    simulation.sensors.*.seed
MIN_RATE_HZ              0.1          simulation.rate_hz, ``analyze --rate``
MAX_RATE_HZ              1e6          simulation.rate_hz, ``analyze --rate``
MAX_STEPS                500,000      control steps: simulation.duration x rate_hz (also
                                      ``simulate --duration``), trajectory.period x rate_hz
MAX_VERIFY_SAMPLES       100,000      ``verify --samples``
MAX_LINT_SAMPLES         40,000       ``lint --samples``
MAX_OPERATIONS           50,000       CasADi operations of one generated function
======================== ============ =========================================================
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_YAML_NODES",
    "MAX_YAML_NESTING",
    "MAX_EXPRESSION_LENGTH",
    "MAX_EXPRESSION_DEPTH",
    "MAX_ABS_NUMBER",
    "MAX_LINKS",
    "MAX_FEATURE_POINTS",
    "MAX_REGIONS",
    "MAX_ORDER",
    "MAX_SEED",
    "MIN_RATE_HZ",
    "MAX_RATE_HZ",
    "MAX_STEPS",
    "MAX_VERIFY_SAMPLES",
    "MAX_LINT_SAMPLES",
    "MAX_OPERATIONS",
    "LIMITS_DOC",
    "check_model_size",
]

#: Largest spec file accepted, in bytes.
MAX_FILE_BYTES = 1_000_000
#: Largest number of YAML nodes, aliases expanded (a "billion laughs" alias bomb).
MAX_YAML_NODES = 100_000
#: Deepest nesting of YAML mappings and lists.
MAX_YAML_NESTING = 50
#: Longest accepted expression text, in characters.
MAX_EXPRESSION_LENGTH = 2000
#: Deepest accepted expression syntax tree (each operator or call adds one level).
MAX_EXPRESSION_DEPTH = 100
#: Largest magnitude of a number of the spec: a product of two such numbers (1e30) is still
#: finite in single precision (FLT_MAX = 3.4e38), and integers up to it are exact in double.
MAX_ABS_NUMBER = 1e15
#: Most links (joints) of a robot. ``regfb generate`` of a 10-link DH arm writes 20 MB (the
#: golden vectors grow with n) in about 70 s; 12 links write 76 MB in 2 min; 16 links had not
#: finished after 5 min at 0.9 GB. The committed specs have up to 6, ``bench --scaling`` 8.
MAX_LINKS = 10
#: Most feature points of x: dim x <= n (J_x J_x^T invertible) and every point has at least 2
#: coordinates, so 10 joints carry at most 5.
MAX_FEATURE_POINTS = 5
#: Most r-regions in all, internal x-regions per feature point, occlusions per sensor.
MAX_REGIONS = 16
#: Largest order of a region function or of the potential: at order 64 a superellipse is within
#: 1.1 % of its bounding box (2^(-1/64) = 0.989 along a diagonal), a higher order changes
#: nothing but the overflow (an order of 1e9 made the test vectors NaN). High orders and large
#: gains can still overflow single precision; ``make test-float`` shows it.
MAX_ORDER = 64
#: Largest seed of a sensor's noise generator.
MAX_SEED = 2**32 - 1
#: Slowest control rate [Hz]: a sample period of at most 10 s (the longest period
#: ``regfb analyze`` searches).
MIN_RATE_HZ = 0.1
#: Fastest control rate [Hz]: a period of 1 us, shorter than one controller step of a 6-DOF arm
#: on a desktop CPU (1.6 us, BENCHMARKS.md).
MAX_RATE_HZ = 1e6
#: Most control steps of a run (duration x rate) and of one trajectory period: ``regfb
#: simulate`` keeps every step in memory and writes it to CSV, measured 2.7 kB of memory and
#: 2.5 kB of CSV a step for the 6-DOF spec (500,000 steps: about 1.4 GB, 1.2 GB); the
#: generated example loop counts steps in an ``int32_t``. 500 s at 1 kHz, 8 times the longest
#: committed run.
MAX_STEPS = 500_000
#: Most random states of ``regfb verify``: 1.8 ms and 5 kB a state for the 6-DOF spec
#: (100,000: 3 min, 0.7 GB); 10 times the default.
MAX_VERIFY_SAMPLES = 100_000
#: Most joint-space samples of ``regfb lint``: 26 kB a sample for the 6-DOF spec (40,000:
#: 27 s, 1.1 GB); 10 times the default.
MAX_LINT_SAMPLES = 40_000
#: Most CasADi operations (``Function.n_instructions``) of one generated function; the
#: compilers' time and memory grow faster than the code. Planar (Lagrangian) arms: 8 links,
#: 46,453 operations, ``generate`` 203 s with the cross compiler at 1.1 GB; 10 links, 106,382
#: operations, 36 min at 2.7 GB. The committed specs have at most 7,712, the ``bench
#: --scaling`` arms 46,453 (built, not generated).
MAX_OPERATIONS = 50_000

#: Where the caps are documented (for messages).
LIMITS_DOC = "docs/spec.md, Limits"


def check_model_size(model: Any) -> None:
    """Raise :class:`~regfb_codegen.errors.SpecError` if a function of ``model`` has more
    than :data:`MAX_OPERATIONS` CasADi operations.

    Parameters
    ----------
    model : Model
        A built model (``model.functions``: name -> :class:`casadi.Function`; ``model.spec``
        names the file in the message).

    Raises
    ------
    SpecError
        Naming the function, its operation count and the cap.
    """
    from regfb_codegen.errors import SpecError

    spec = getattr(model, "spec", None)
    for name, fn in dict(model.functions).items():
        count = int(fn.n_instructions()) if hasattr(fn, "n_instructions") else 0
        if count > MAX_OPERATIONS:
            raise SpecError(
                f"the generated function '{name}' would have {count:,} operations, at most "
                f"{MAX_OPERATIONS:,} are allowed ({LIMITS_DOC}): use fewer links, feature "
                "points or regions, or simpler expressions",
                file=getattr(spec, "file", None),
            )
