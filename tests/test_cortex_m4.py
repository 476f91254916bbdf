"""The Cortex-M4 target: startup code, linker script and Makefile fragment of
``templates/cortex_m4/``, run bare-metal on QEMU's mps2-an386 board with semihosting, and the
size / stack helpers of :mod:`regfb_codegen.emit.firmware_report`.

A demo program stands in for a generated controller: ``demo_ctrl.c`` (a "controller" in
``real_t``, double or, with ``-DDEMO_SINGLE_PRECISION``, float with ``sinf``...) and
``demo_main.c`` (a golden-vector check of it, libm checks in both precisions, the .data/.bss
set-up, the FPU's sticky flags, and deliberate faults chosen with ``-DDEMO_FAULT=N``). It is
built with the rendered Makefile fragment, as a generated controller's ``make test-cortex-m4``
builds its test runner.

The cross tools are required (CI installs ``gcc-arm-none-eabi libnewlib-arm-none-eabi
qemu-system-arm``): without them these tests fail, they are not skipped.

``python tests/test_cortex_m4.py DIR`` writes the demo (templates rendered, sources,
Makefile) to DIR, for working on it by hand.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
if str(REPO) not in sys.path:  # `python tests/test_cortex_m4.py DIR`
    sys.path.insert(0, str(REPO))

from regfb_codegen.emit import firmware_report as fw  # noqa: E402
from regfb_codegen.emit.codegen import template_env  # noqa: E402

RUN_TIMEOUT = 60.0  # seconds; the demo runs in well under one
STACK_SIZE = 65536

# Rendered template -> file name in the build folder.
TEMPLATES = {
    "cortex_m4/startup_cm4.c.j2": "cortex_m4/startup_cm4.c",
    "cortex_m4/cm4_support.h.j2": "cortex_m4/cm4_support.h",
    "cortex_m4/mps2_an386.ld.j2": "cortex_m4/mps2_an386.ld",
    "cortex_m4/Makefile.cm4.j2": "Makefile.cm4",
}
CONTEXT = {
    "header_c": "/* regfb test: Cortex-M4 demo. */",
    "header_sh": "# regfb test: Cortex-M4 demo.",
    "prefix": "demo",
    "P": "DEMO",
    "cm4_sources": "demo_main.c demo_ctrl.c",
    "cm4_name": "demo",
    "cm4_stack_size": STACK_SIZE,
}

# Golden vector of demo_ctrl_step at q = (0.5, 0.25), from Python's math (double):
# |q|, sin(q0)^2 + cos(q1), atan2(q1, q0) * exp(-q0).
GOLDEN = (0.5590169943749475, 1.198761268776575, 0.281216490161444)

DEMO_CTRL_H = """\
/* Stand-in for a generated controller: double, or float with -DDEMO_SINGLE_PRECISION. */
#ifndef DEMO_CTRL_H
#define DEMO_CTRL_H
#ifdef DEMO_SINGLE_PRECISION
typedef float demo_real_t;
#else
typedef double demo_real_t;
#endif
#define DEMO_CTRL_N_OUT 3
void demo_ctrl_step(const demo_real_t q[2], demo_real_t out[DEMO_CTRL_N_OUT]);
#endif
"""

DEMO_CTRL_C = """\
#include <math.h>

#include "demo_ctrl.h"

#ifdef DEMO_SINGLE_PRECISION
#define DEMO_SIN sinf
#define DEMO_COS cosf
#define DEMO_SQRT sqrtf
#define DEMO_ATAN2 atan2f
#define DEMO_EXP expf
#else
#define DEMO_SIN sin
#define DEMO_COS cos
#define DEMO_SQRT sqrt
#define DEMO_ATAN2 atan2
#define DEMO_EXP exp
#endif

void demo_ctrl_step(const demo_real_t q[2], demo_real_t out[DEMO_CTRL_N_OUT])
{
    demo_real_t w[8]; /* fixed-size work memory on the stack, as the generated core */
    int i;
    w[0] = q[0] * q[0] + q[1] * q[1];
    w[1] = DEMO_SIN(q[0]);
    w[2] = DEMO_COS(q[1]);
    w[3] = DEMO_ATAN2(q[1], q[0]);
    w[4] = DEMO_EXP(-q[0]);
    for (i = 5; i < 8; ++i) {
        w[i] = w[i - 5] * w[i - 4];
    }
    out[0] = DEMO_SQRT(w[0]);
    out[1] = w[1] * w[1] + w[2];
    out[2] = w[3] * w[4] + (w[5] - w[0] * w[1]) * w[7] * (demo_real_t)0;
}
"""

DEMO_MAIN_C = r"""
/* Cortex-M4 harness demo: golden vector, double and float libm, .data/.bss, FPSCR flags,
 * exit status (-DDEMO_EXIT=N) and deliberate faults (-DDEMO_FAULT=1..5). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "cm4_support.h"
#include "demo_ctrl.h"

#ifndef DEMO_EXIT
#define DEMO_EXIT 0
#endif
#ifndef DEMO_FAULT
#define DEMO_FAULT 0
#endif

static volatile double g_data_double = 1.25; /* .data */
static volatile int32_t g_data_int = 42;     /* .data */
static volatile int32_t g_bss[64];           /* .bss */

/* Inputs through volatiles so nothing folds at compile time. */
static volatile double in_d = 0.5;
static volatile float in_f = 0.5f;

static int failures;

static void check_d(const char *what, double got, double want, double tol)
{
    const double err = fabs(got - want) / fmax(fabs(want), 1.0);
    const int ok = err <= tol;
    printf("%s double %-6s = %.17g (want %.17g, rel err %.3g)\n", ok ? "ok  " : "FAIL", what,
           got, want, err);
    failures += !ok;
}

static void check_f(const char *what, float got, double want, double tol)
{
    const double err = fabs((double)got - want) / fmax(fabs(want), 1.0);
    const int ok = err <= tol;
    printf("%s float  %-6s = %.9g (want %.17g, rel err %.3g)\n", ok ? "ok  " : "FAIL", what,
           (double)got, want, err);
    failures += !ok;
}

#if DEMO_FAULT == 3
static volatile uint32_t sink;
static uint32_t recurse(uint32_t n)
{
    volatile uint32_t pad[64];
    pad[n % 64u] = n;
    sink = pad[(n + 1u) % 64u];
    return n == 0xFFFFFFFFu ? 0u : recurse(n + 1u) + pad[n % 64u];
}
#elif DEMO_FAULT >= 5
static volatile uint8_t big_sink;
static void __attribute__((noinline)) big_frame(void)
{
    /* SP jumps over the 1 KiB guard; the writes then go up through heap, guard, stack. */
    volatile uint8_t big[(DEMO_STACK_SIZE) + 8192];
    uint32_t k;
    for (k = 0; k < sizeof big; k += 64u) {
        big[k] = (uint8_t)k;
    }
    big_sink = big[64];
}
#endif

int main(void)
{
    static const double golden[DEMO_CTRL_N_OUT] = {GOLDEN_0, GOLDEN_1, GOLDEN_2};
    demo_real_t q[2];
    demo_real_t out[DEMO_CTRL_N_OUT];
    double worst = 0.0;
    uint32_t flags, mark, step_stack;
    int i;

    printf("cm4demo: %s build on Cortex-M4 over semihosting\n",
           sizeof(demo_real_t) == sizeof(float) ? "float" : "double");
    if (g_data_double != 1.25 || g_data_int != 42) {
        printf("FAIL .data not initialised\n");
        ++failures;
    }
    for (i = 0; i < 64; ++i) {
        if (g_bss[i] != 0) {
            printf("FAIL .bss not zero\n");
            ++failures;
            break;
        }
    }

    q[0] = (demo_real_t)in_d;
    q[1] = (demo_real_t)(in_d * 0.5);
    cm4_fpscr_clear();
    mark = cm4_stack_mark();
    demo_ctrl_step(q, out);
    step_stack = cm4_stack_high_water() - mark;
    flags = cm4_fpscr() & CM4_FPSCR_TRAP_MASK;
    printf("[cm4] stack of demo_ctrl_step: %lu bytes\n", (unsigned long)step_stack);
    for (i = 0; i < DEMO_CTRL_N_OUT; ++i) {
        const double err = fabs((double)out[i] - golden[i]) / fmax(fabs(golden[i]), 1.0);
        worst = err > worst ? err : worst;
    }
    {
        const double tol = sizeof(demo_real_t) == sizeof(float) ? 1e-6 : 1e-14;
        printf("%s golden vector: max rel err %.3g (tol %.3g)\n", worst <= tol ? "ok  " : "FAIL",
               worst, tol);
        failures += worst > tol;
    }
    printf("%s FPSCR IOC/DZC/OFC after the step: 0x%lx\n", flags ? "FAIL" : "ok  ",
           (unsigned long)flags);
    failures += flags != 0u;

    check_d("sin", sin(in_d), 0.479425538604203, 1e-15);
    check_d("sqrt", sqrt(in_d + 1.5), 1.4142135623730951, 1e-15);
    check_d("pow", pow(in_d + 1.5, in_d), 1.4142135623730951, 1e-15);
    check_d("exp", exp(in_d), 1.6487212707001282, 1e-15);
    check_d("atan2", atan2(in_d, -in_d), 2.356194490192345, 1e-15);
    check_f("sinf", sinf(in_f), 0.479425538604203, 2e-7);
    check_f("sqrtf", sqrtf(in_f + 1.5f), 1.4142135623730951, 2e-7);
    check_f("powf", powf(in_f + 1.5f, in_f), 1.4142135623730951, 2e-7);
    check_f("expf", expf(in_f), 1.6487212707001282, 2e-7);
    check_f("div", in_f / 3.0f, 0.16666666666666666, 2e-7);
    {
        volatile float zero = 0.0f;
        float r;
        cm4_fpscr_clear();
        r = 1.0f / zero;
        flags = cm4_fpscr() & CM4_FPSCR_DZC;
        printf("%s FPSCR DZC set by 1.0f/0.0f = %g: 0x%lx\n", flags ? "ok  " : "FAIL", (double)r,
               (unsigned long)flags);
        failures += flags == 0u;
    }

#if DEMO_FAULT == 1
    printf("cm4demo: executing a permanently undefined instruction\n");
    __asm__ volatile("udf #0");
#elif DEMO_FAULT == 2
    {
        void (*volatile bad)(void) = (void (*)(void))0x30000001u; /* unmapped */
        printf("cm4demo: calling through an invalid pointer\n");
        bad();
    }
#elif DEMO_FAULT == 3
    printf("cm4demo: unbounded recursion\n");
    printf("%lu\n", (unsigned long)recurse(0u));
#elif DEMO_FAULT == 4
    {
        volatile int32_t zero = 0;
        printf("cm4demo: integer division by zero\n");
        printf("%ld\n", (long)(g_data_int / zero));
    }
#elif DEMO_FAULT >= 5
    printf("cm4demo: one frame larger than the stack\n");
    big_frame();
#endif

    printf("cm4demo: %d failure(s)\n", failures);
    return failures ? 1 : DEMO_EXIT;
}
"""

WRAPPER_MAKEFILE = """\
# The demo's Makefile: the Cortex-M4 fragment, included as a generated Makefile would.
CM4_CPPFLAGS = -I. -Icortex_m4 -DCM4_REPORT_STACK=1 -DDEMO_STACK_SIZE={stack} \\
	-DGOLDEN_0={g0!r} -DGOLDEN_1={g1!r} -DGOLDEN_2={g2!r}
include Makefile.cm4
"""


def write_demo(dest: Path) -> Path:
    """Render the Cortex-M4 templates and write the demo sources and Makefile into *dest*."""
    env = template_env()
    (dest / "cortex_m4").mkdir(parents=True, exist_ok=True)
    for template, name in TEMPLATES.items():
        (dest / name).write_text(env.get_template(template).render(CONTEXT), encoding="utf-8")
    (dest / "demo_ctrl.h").write_text(DEMO_CTRL_H, encoding="utf-8")
    (dest / "demo_ctrl.c").write_text(DEMO_CTRL_C, encoding="utf-8")
    (dest / "demo_main.c").write_text(DEMO_MAIN_C.lstrip(), encoding="utf-8")
    g0, g1, g2 = GOLDEN
    (dest / "Makefile").write_text(
        WRAPPER_MAKEFILE.format(stack=STACK_SIZE, g0=g0, g1=g1, g2=g2), encoding="utf-8"
    )
    return dest


def make(demo: Path, *args: str) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(
        ["make", "--no-print-directory", "-C", str(demo), *args],
        capture_output=True,
        text=True,
        timeout=600,
        stdin=subprocess.DEVNULL,
    )
    assert proc.returncode == 0, f"make {' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


def build_variant(demo: Path, name: str, cflags: str, ldflags: str = "") -> Path:
    """The double ELF built with extra *cflags* / *ldflags* in its own build folder."""
    build = f"build/{name}"
    make(
        demo,
        f"CM4_BUILD={build}",
        f"CM4_DOUBLE_CFLAGS={cflags}",
        f"CM4_LDFLAGS_EXTRA={ldflags}",
        f"{build}/double/demo.elf",
    )
    return demo / build / "double" / "demo.elf"


@pytest.fixture(scope="module")
def tools() -> None:
    try:
        fw.require_tools()
    except fw.FirmwareToolError as exc:
        pytest.fail(str(exc), pytrace=False)


@pytest.fixture(scope="module")
def demo(tools: None, tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = write_demo(tmp_path_factory.mktemp("cm4demo"))
    make(d, "-j2", "cm4-build")
    return d


def _elf(demo: Path, variant: str) -> Path:
    return demo / "build" / "cm4" / variant / "demo.elf"


# --------------------------------------------------------------------------------------------
# runs


def test_make_test_cortex_m4_runs_both_variants(demo: Path) -> None:
    proc = make(demo, "test-cortex-m4")
    assert "cm4demo: double build" in proc.stdout
    assert "cm4demo: float build" in proc.stdout
    assert proc.stdout.count("cm4demo: 0 failure(s)") == 2, proc.stdout
    assert "FAIL" not in proc.stdout


@pytest.mark.parametrize("variant", ["double", "float"])
def test_golden_vector_and_libm_results(demo: Path, variant: str) -> None:
    proc = fw.run_qemu(_elf(demo, variant), timeout=RUN_TIMEOUT)
    out = proc.stdout
    assert proc.returncode == 0, out + proc.stderr
    assert f"cm4demo: {variant} build" in out
    m = re.search(r"(\w+)\s+golden vector: max rel err (\S+) \(tol (\S+)\)", out)
    assert m and m.group(1) == "ok", out
    err, tol = float(m.group(2)), float(m.group(3))
    assert err <= tol
    if variant == "float":
        assert err > 1e-12, "a float build should show single-precision rounding"
    checks = re.findall(r"^(ok  |FAIL) (double|float) +(\w+) += (\S+)", out, re.M)
    assert len(checks) == 10, out
    assert all(status == "ok  " for status, *_ in checks), out
    values = {name: float(v) for _s, _p, name, v in checks}
    assert values["sqrt"] == 1.4142135623730951  # correctly rounded double on the target
    assert abs(values["sqrtf"] - 1.4142135623730951) < 1.2e-7
    assert "FPSCR DZC set by" in out and "FAIL" not in out


def test_exit_status_propagates(demo: Path) -> None:
    assert fw.run_qemu(_elf(demo, "double"), timeout=RUN_TIMEOUT).returncode == 0
    elf = build_variant(demo, "exit3", "-DDEMO_EXIT=3")
    proc = fw.run_qemu(elf, timeout=RUN_TIMEOUT)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert "cm4demo: 0 failure(s)" in proc.stdout  # exited through exit(), stdio flushed


NO_GUARD = "-Wl,--defsym=__stack_guard_size__=0"
FAULTS = {
    "udf": (1, "", ["HardFault (exception 3)", "UNDEFINSTR", "FORCED"]),
    "bad_pointer": (2, "", ["HardFault (exception 3)", "IBUSERR"]),
    "recursion_into_the_guard": (3, "", ["MSTKERR", "SP below the stack limit: stack overflow"]),
    "div_by_zero": (4, "", ["DIVBYZERO"]),
    "frame_over_the_guard": (5, "", ["DACCVIOL", "SP below the stack limit: stack overflow"]),
    "frame_over_the_stack_no_guard": (6, NO_GUARD, ["*** cortex-m4: stack overflow ("]),
}


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_fault_is_reported_and_exits_nonzero(demo: Path, fault: str) -> None:
    number, ldflags, expected = FAULTS[fault]
    elf = build_variant(demo, f"fault{number}", f"-DDEMO_FAULT={number}", ldflags)
    proc = fw.run_qemu(elf, timeout=RUN_TIMEOUT)  # a hang would raise FirmwareToolError
    out = proc.stdout + proc.stderr
    assert proc.returncode == fw.FAULT_EXIT_CODE, out
    for text in expected:
        assert text in out, out
    if not ldflags:  # a fault stops the program: main never gets to its last line
        assert "cm4demo: 0 failure(s)" not in out


# --------------------------------------------------------------------------------------------
# memory layout, sizes, stack


def _symbols(elf: Path) -> dict[str, int]:
    out = subprocess.run(
        [fw.cross_tool("nm"), str(elf)], capture_output=True, text=True, check=True
    ).stdout
    syms = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3:
            syms[parts[2]] = int(parts[0], 16)
    return syms


def test_memory_map(demo: Path) -> None:
    elf = _elf(demo, "double")
    syms = _symbols(elf)
    assert syms["cm4_vector_table"] == 0
    assert syms["__stack_top__"] == 0x20400000
    assert syms["__stack_limit__"] == 0x20400000 - STACK_SIZE
    assert syms["__stack_guard__"] == syms["__stack_limit__"] - 1024
    assert syms["__data_start__"] == 0x20000000
    assert syms["__data_load__"] < 0x00400000  # .data's image is in code RAM
    assert syms["__bss_start__"] >= syms["__data_end__"]
    assert syms["end"] >= syms["__bss_end__"]
    assert syms["Reset_Handler"] < 0x00400000
    # the initial SP and reset vector as the core reads them
    raw = subprocess.run(
        [fw.cross_tool("objcopy"), "-O", "binary", "-j", ".vectors", str(elf), "/dev/stdout"],
        capture_output=True,
        check=True,
    ).stdout
    assert len(raw) == (16 + 32) * 4
    assert int.from_bytes(raw[0:4], "little") == 0x20400000
    assert int.from_bytes(raw[4:8], "little") == syms["Reset_Handler"] | 1  # Thumb bit


def test_parse_size(demo: Path) -> None:
    for variant in ("double", "float"):
        size = fw.parse_size(_elf(demo, variant))
        assert 10_000 < size["text"] < 4 * 2**20
        assert 0 < size["data"] < 16_384
        assert 64 * 4 <= size["bss"] < STACK_SIZE  # the stack and heap are not sections
        assert size["total"] == size["text"] + size["data"] + size["bss"]
        assert size["sections"][".vectors"] == (16 + 32) * 4
        assert ".debug_info" not in size["sections"]
    ctrl = fw.parse_size(demo / "build" / "cm4" / "float" / "demo_ctrl.o")
    assert 0 < ctrl["text"] < 4096 and ctrl["data"] == 0 and ctrl["bss"] == 0


def test_parse_stack_usage_and_call_graph(demo: Path) -> None:
    build = demo / "build" / "cm4" / "double"
    su = sorted(build.rglob("*.su"))
    ci = sorted(build.rglob("*.ci"))
    assert len(su) == 3 and len(ci) == 3
    frames = fw.parse_stack_usage(su)
    assert frames["demo_ctrl_step"] > 0
    assert 0 < frames["main"] < 1024
    assert "Reset_Handler" in frames and "cm4_fault_report" in frames
    assert fw.unbounded_functions(su) == []
    worst = fw.worst_stack("Reset_Handler", ci)
    assert worst["path"][:2] == ["Reset_Handler", "main"]
    assert worst["bytes"] >= frames["Reset_Handler"] + frames["main"]
    assert "printf" in worst["unresolved"] and not worst["recursive"]
    ctrl = fw.worst_stack("demo_ctrl_step", ci)
    assert ctrl["bytes"] == frames["demo_ctrl_step"]
    assert {"sin", "cos", "atan2", "exp", "sqrt"} <= set(ctrl["unresolved"])
    float_frames = fw.parse_stack_usage(sorted((build.parent / "float").rglob("*.su")))
    assert 0 < float_frames["demo_ctrl_step"] <= frames["demo_ctrl_step"]


def test_measured_stack_high_water(demo: Path) -> None:
    proc = fw.run_qemu(_elf(demo, "double"), timeout=RUN_TIMEOUT)
    used, size = fw.parse_stack_high_water(proc.stdout)
    assert size == STACK_SIZE
    frames = fw.parse_stack_usage(sorted((demo / "build" / "cm4" / "double").rglob("*.su")))
    assert frames["main"] + frames["demo_ctrl_step"] < used < 16_384
    step = int(re.search(r"\[cm4\] stack of demo_ctrl_step: (\d+) bytes", proc.stdout).group(1))
    # its own frame plus libm's sin/cos/atan2/exp/sqrt and libgcc's soft double
    assert frames["demo_ctrl_step"] < step < used


def test_float_build_has_no_double_math(demo: Path) -> None:
    f = fw.double_math_symbols([demo / "build" / "cm4" / "float" / "demo_ctrl.o"])
    assert f == []
    d = fw.double_math_symbols([demo / "build" / "cm4" / "double" / "demo_ctrl.o"])
    assert {"sin", "cos", "sqrt", "__aeabi_dmul"} <= set(d)


STRICT = "-std=c99 -Wall -Wextra -Wpedantic -Wconversion -Wshadow -Wdouble-promotion -Werror"


def test_startup_is_clean_under_strict_warnings(demo: Path) -> None:
    make(demo, "CM4_BUILD=build/strict", f"CM4_WARN={STRICT}", "build/strict/double/demo.elf")


# --------------------------------------------------------------------------------------------
# helpers without the cross tools


def test_missing_tools_fail_with_install_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CROSS", "no-such-cross-")
    with pytest.raises(fw.FirmwareToolError) as exc:
        fw.require_tools()
    assert "no-such-cross-gcc" in str(exc.value)
    assert "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm" in str(exc.value)


def test_parse_stack_usage_format(tmp_path: Path) -> None:
    a = tmp_path / "a.su"
    a.write_text(
        "src/a.c:3:6:f\t16\tstatic\n"
        "src/a.c:9:13:helper\t40\tstatic\n"
        "src/a.c:20:6:vla\t24\tdynamic\n"
        "src/a.c:30:6:g.constprop.0\t8\tdynamic,bounded\n",
        encoding="utf-8",
    )
    b = tmp_path / "b.su"
    b.write_text("b.c:1:13:helper\t56\tstatic\n", encoding="utf-8")
    frames = fw.parse_stack_usage([a, b])
    assert frames == {"f": 16, "helper": 56, "vla": 24, "g.constprop.0": 8}
    assert fw.unbounded_functions([a, b]) == ["vla"]


def test_worst_stack_on_a_synthetic_call_graph(tmp_path: Path) -> None:
    ci = tmp_path / "x.ci"
    ci.write_text(
        textwrap.dedent(
            """\
            graph: { title: "x.c"
            node: { title: "root" label: "root\\nx.c:1:6\\n16 bytes (static)" }
            node: { title: "a" label: "a\\nx.c:2:6\\n100 bytes (static)" }
            node: { title: "b" label: "b\\nx.c:3:6\\n40 bytes (static)" }
            node: { title: "c" label: "c\\nx.c:4:6\\n8 bytes (dynamic,bounded)" }
            node: { title: "sin" label: "sin\\nmath.h:88:15" shape : ellipse }
            edge: { sourcename: "root" targetname: "a" label: "x.c:1:20" }
            edge: { sourcename: "root" targetname: "b" label: "x.c:1:30" }
            edge: { sourcename: "b" targetname: "c" label: "x.c:3:20" }
            edge: { sourcename: "c" targetname: "sin" label: "x.c:4:20" }
            edge: { sourcename: "c" targetname: "b" label: "x.c:4:30" }
            }
            """
        ),
        encoding="utf-8",
    )
    w = fw.worst_stack("root", [ci])
    assert w["bytes"] == 116 and w["path"] == ["root", "a"]
    assert w["unresolved"] == ["sin"] and w["recursive"] is True
    assert fw.worst_stack("b", [ci])["bytes"] == 48
    with pytest.raises(KeyError):
        fw.worst_stack("sin", [ci])


def test_qemu_command_line() -> None:
    cmd = fw.qemu_command("prog.elf")
    assert cmd[0] == os.environ.get("QEMU", "qemu-system-arm")
    joined = " ".join(cmd)
    assert "-M mps2-an386 -cpu cortex-m4" in joined
    assert "-semihosting-config enable=on,target=native" in joined
    assert cmd[-2:] == ["-kernel", "prog.elf"]


if __name__ == "__main__":
    print(write_demo(Path(sys.argv[1]).resolve()))
