#!/usr/bin/env python3
"""The embedded budget of the paper's arm (issue 17, item 5).

`python bench/embedded.py [--quick] [--json FILE]`.

The single-precision build of robot_specs/canterbury_arm.yaml (model + controller) cross-compiled
for a Cortex-M4F with arm-none-eabi-gcc, and three figures beside their goals:

* text: the Berkeley `text` (code and read-only data) of the two objects, NAME_model.o and
  NAME_control.o (which includes the runtime's flexarm_control.c), and of an image linked with
  --gc-sections from the controller's step function alone (what control_step reaches, newlib's
  libm and libc functions that it calls included). The goal (48 KB) is judged on the linked image.
* stack: the deepest call chain from each control step entry point of NAME_control.h, each
  function's static frame summed along every path of the call graph. Our functions' frames and
  calls come from GCC (-fstack-usage, -fcallgraph-info=su: the .ci files, VCG, that hold each
  function's frame and its call edges); the library functions they call (sinf, cosf, memcpy...)
  were not compiled here, so theirs come from the disassembly of the linked image (every push,
  vpush and sub sp of the function summed: an upper bound of its frame, checked against the .su
  figures of our own functions). The goal (1 KB) is the worst entry's chain. The step's arrays
  are in the caller's workspace (NAME_control_work), not on this stack: its size on the target,
  and the controller state's, are reported beside it (static memory the caller owns).
* time: instructions per control_step call, counted by qemu-system-arm (machine mps2-an386, a
  Cortex-M4 with its FPU) with -icount: every instruction advances the virtual clock by
  2^ICOUNT_SHIFT ns and the guest reads SysTick around each call, calibrated by a loop of known
  instruction count. qemu has no cycle model: these are instructions, not cycles. Where
  qemu-system-arm is absent the figure falls back to the operation count of the model kernels
  that control_step reaches (say so: `method`).

Nothing here is asserted: the goals are printed met or not. tests/test_embedded.py tests the
measuring (the call-graph summation, the disassembly frames). CI has the cross compiler
(scripts/test.sh installs gcc-arm-none-eabi); the instruction count needs qemu-system-arm too
(QEMU_INSTALL), else the fallback says why.
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import ROOT, table  # noqa: E402  (bench/common.py)

SPEC = ROOT / "robot_specs" / "canterbury_arm.yaml"
CPU = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]
CFLAGS = [*CPU, "-std=c99", "-O2", "-ffunction-sections", "-fdata-sections", "-fstack-usage",
          "-fcallgraph-info=su"]
LDFLAGS = [*CPU, "--specs=nano.specs", "-nostartfiles", "-Wl,--gc-sections"]
TEXT_BUDGET = 48 * 1024
STACK_BUDGET = 1024
QEMU = "qemu-system-arm"
QEMU_MACHINE = "mps2-an386"
ICOUNT_SHIFT = 6      # 64 ns of virtual time an instruction: SysTick (25 MHz) ticks 1.6 times each
QEMU_INSTALL = "apt-get install -y --no-install-recommends qemu-system-arm"
CROSS_INSTALL = "apt-get install -y gcc-arm-none-eabi   (its recommended libnewlib-arm-none-eabi too)"
# the paper's adaptive experiment (tests/test_embedded.py): the adapted parameters and their gains
PAPER_ALPHA = ["link2.m", "link3.m", "link1.Izz", "link2.Izz", "link3.Izz", "link2.mx", "link3.mx",
               "rotor1.I", "rotor2.I", "rotor3.I"]
PAPER_GAMMA = [14, 10, 8, 0.7, 0.05, 15, 1, 8, 7, 2]


def tool(name):
    """arm-none-eabi-NAME, or None."""
    return shutil.which(f"arm-none-eabi-{name}")


def run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], check=True, capture_output=True, text=True, **kw)


# -- the call graph and its deepest chain ------------------------------------------------------

_NODE = re.compile(r'node:\s*\{\s*title:\s*"([^"]*)"\s*label:\s*"([^"]*)"')
_EDGE = re.compile(r'edge:\s*\{\s*sourcename:\s*"([^"]*)"\s*targetname:\s*"([^"]*)"')
_FRAME = re.compile(r"(\d+) bytes \(([^)]*)\)")
INDIRECT = "__indirect_call"


class CallGraph:
    """Functions (by title: the name, or FILE:name for a static function as GCC's .ci writes it)
    with their frames and calls. `frames[title] = (bytes, kind, source)`; `calls[title]` the
    titles called; a title with no frame is a function defined nowhere we looked."""

    def __init__(self):
        self.frames: dict[str, tuple[int, str, str]] = {}
        self.calls: dict[str, set[str]] = {}
        self.names: dict[str, str] = {}

    def add_ci(self, path):
        """One .ci file of -fcallgraph-info=su."""
        text = Path(path).read_text()
        for title, label in _NODE.findall(text):
            parts = label.split("\\n")
            self.names.setdefault(title, parts[0].removeprefix("__builtin_"))
            frame = _FRAME.search(label)
            if frame:
                self.frames[title] = (int(frame.group(1)), frame.group(2), "su")
            self.calls.setdefault(title, set())
        for source, target in _EDGE.findall(text):
            self.calls.setdefault(source, set()).add(target)
            self.calls.setdefault(target, set())

    def add_disassembled(self, functions):
        """Frames and calls of the functions no .ci defines (the libraries'), from
        disassembly_frames."""
        for name, (size, callees, notes) in functions.items():
            if name in self.frames:
                continue
            self.frames[name] = (size, "disassembly" + (f" ({'; '.join(notes)})" if notes else ""),
                                 "disassembly")
            self.names.setdefault(name, name)
            self.calls.setdefault(name, set()).update(callees)
            for c in callees:
                self.calls.setdefault(c, set())

    def name(self, title):
        return self.names.get(title, title)

    def deepest(self, entry, sources=None):
        """(bytes, [titles], problems): the worst sum of frames along a call path from entry.
        problems lists what makes the figure a lower bound: recursion, indirect calls, functions
        without a frame (treated as 0). With `sources` (e.g. {"su"}) a function whose frame came
        from elsewhere, or that has none, ends the path and counts 0."""
        memo: dict[str, tuple[int, list[str]]] = {}
        problems: list[str] = []
        active: list[str] = []

        def walk(title):
            if title in memo:
                return memo[title]
            if title in active:
                loop = active[active.index(title):] + [title]
                problems.append("recursion: " + " -> ".join(self.name(t) for t in loop))
                return 0, []
            if title == INDIRECT:
                problems.append("an indirect call from " + self.name(active[-1]))
                return 0, []
            own = self.frames.get(title)
            if sources is not None and (own is None or own[2] not in sources):
                return 0, []
            active.append(title)
            if own is None:
                problems.append(f"no frame for {self.name(title)} (counted as 0)")
            best, path = 0, []
            for callee in sorted(self.calls.get(title, ())):
                size, sub = walk(callee)
                if size > best or not path:
                    best, path = size, sub
            active.pop()
            memo[title] = ((own[0] if own else 0) + best, [title] + path)
            return memo[title]

        size, path = walk(entry)
        return size, path, sorted(set(problems))


# -- frames from a disassembly (the library functions) -----------------------------------------

_HEADER = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
_INSN = re.compile(r"^\s*([0-9a-f]+):\s+(\S+)\s*(.*)$")
_BRANCH = re.compile(r"^b(eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)?(\.[nw])?$")
_TARGET = re.compile(r"<([^>+]+)(\+0x[0-9a-f]+)?>")


def _register_bytes(operands):
    """Bytes of the register list {..} in operands: s registers 4, d registers 8, core ones 4."""
    inside = re.search(r"\{([^}]*)\}", operands)
    total = 0
    for item in (inside.group(1).split(",") if inside else []):
        item = item.strip()
        width = 8 if item.startswith("d") else 4
        if "-" in item:
            a, b = item.split("-")
            total += width * (int(b.strip()[1:]) - int(a.strip()[1:]) + 1)
        elif item:
            total += width
    return total


def _immediate(text):
    return int(text.lstrip("#"), 0)


def disassembly_frames(elf, objdump=None, readelf=None):
    """{function: (frame bytes, {callees}, [notes])} of every function of an ARM (Thumb) ELF, from
    `objdump -d`: the frame is the sum of every stack decrement in the function (push, vpush,
    stmdb/vstmdb sp!, sub sp #N, a store with sp pre-decrement), an upper bound of its deepest
    frame when it has one prologue; the callees are bl targets and branches to another
    function's start (tail calls, counted as calls: an upper bound again). Notes: a register
    stack adjustment or an indirect call (blx), which the figure cannot bound."""
    objdump = objdump or tool("objdump")
    readelf = readelf or tool("readelf")
    functions = set()
    for line in run([readelf, "-sW", elf]).stdout.splitlines():
        cols = line.split()
        if len(cols) >= 8 and cols[3] == "FUNC":
            functions.add(cols[7])
    out: dict[str, list] = {}
    current = None
    for line in run([objdump, "-d", "--no-show-raw-insn", elf]).stdout.splitlines():
        header = _HEADER.match(line)
        if header:
            if header.group(2) in functions:   # a local label inside a function stays in it
                current = header.group(2)
                out.setdefault(current, [0, set(), []])
            continue
        insn = _INSN.match(line)
        if not insn or current is None:
            continue
        mnemonic, operands = insn.group(2), re.split(r"\s*[@;]", insn.group(3))[0].strip()
        entry = out[current]
        base = mnemonic.split(".")[0]
        pushes = base in ("stmdb", "vstmdb", "stmfd") and operands.startswith("sp!")
        if base in ("push", "vpush") or pushes:
            entry[0] += _register_bytes(operands)
        elif base in ("sub", "subw", "subs") and re.match(r"^sp,\s*(sp,\s*)?[^,]+$", operands):
            value = operands.split(",")[-1].strip()
            if value.startswith("#"):
                entry[0] += _immediate(value)
            else:
                entry[2].append(f"sp lowered by a register ({mnemonic} {operands})")
        elif base.startswith(("str", "vstr")) and re.search(r"\[sp,\s*#-(\w+)\]!", operands):
            entry[0] += int(re.search(r"\[sp,\s*#-(\w+)\]!", operands).group(1), 0)
        elif base == "bl":
            target = _TARGET.search(operands)
            if target:
                entry[1].add(target.group(1))
        elif base == "blx":
            target = _TARGET.search(operands)
            if target:
                entry[1].add(target.group(1))
            else:
                entry[2].append(f"indirect call ({mnemonic} {operands})")
        elif _BRANCH.match(mnemonic):
            target = _TARGET.search(operands)
            if target and not target.group(2) and target.group(1) != current \
                    and target.group(1) in functions:
                entry[1].add(target.group(1))
    return {name: (size, callees, sorted(set(notes))) for name, (size, callees, notes) in out.items()}


def stack_usage(su_files):
    """{function: (bytes, kind)} from -fstack-usage .su files."""
    usage = {}
    for su in su_files:
        for line in Path(su).read_text().splitlines():
            where, size, kind = line.split("\t")
            usage[where.rsplit(":", 1)[-1]] = (int(size), kind)
    return usage


# -- cross-compiling and linking ---------------------------------------------------------------

LINKER_SCRIPT = """\
/* bench/embedded.py: the MPS2 AN386 (qemu mps2-an386): 4 MB of SSRAM at 0, 4 MB at 0x20000000 */
MEMORY
{
  CODE (rwx) : ORIGIN = 0x00000000, LENGTH = 4M
  DATA (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
SECTIONS
{
  .text : { KEEP(*(.vectors)) *(.text*) *(.rodata*) *(.glue_7*) *(.eh_frame*) } > CODE
  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > CODE
  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > CODE
  .data : { *(.data*) } > DATA
  .bss (NOLOAD) : { __bss_start__ = .; *(.bss*) *(COMMON) . = ALIGN(4); __bss_end__ = .; } > DATA
  __stack_top = ORIGIN(DATA) + LENGTH(DATA);
}
"""


def cross_compile(out, name, work):
    """NAME_model.o and NAME_control.o (with their .su and .ci) in work; returns their paths."""
    gcc = tool("gcc")
    objects = []
    for stem in (f"{name}_model", f"{name}_control"):
        obj = work / f"{stem}.o"
        run([gcc, *CFLAGS, "-I", out, "-c", out / f"{stem}.c", "-o", obj], cwd=work)
        objects.append(obj)
    return objects


def static_bytes(out, name, work):
    """{structure: bytes on the target} of the caller-owned NAME_control_work and
    NAME_control_state: the symbol sizes of an object defining one of each."""
    source, obj = work / "sizes.c", work / "sizes.o"
    source.write_text(f'#include "{name}_control.h"\n{name}_control_work bench_work;\n'
                      f'{name}_control_state bench_state;\n')
    run([tool("gcc"), *CPU, "-std=c99", "-fno-common", "-I", out, "-c", source, "-o", obj], cwd=work)
    sizes = {}
    for line in run([tool("readelf"), "-sW", obj]).stdout.splitlines():
        cols = line.split()
        if len(cols) >= 8 and cols[3] == "OBJECT" and cols[7] in ("bench_work", "bench_state"):
            sizes[{"bench_work": "control_work", "bench_state": "control_state"}[cols[7]]] = \
                int(cols[2], 0)
    return sizes


def text_bytes(paths):
    """{path name: Berkeley text} of objects or images."""
    lines = run([tool("size"), *paths]).stdout.splitlines()[1:]
    return {Path(line.split()[-1]).name: int(line.split()[0]) for line in lines}


def _library(member):
    for lib in ("libm", "libc", "libgcc", "libnosys"):
        if f"/{lib}" in member or member.startswith(lib):
            return lib
    return "ours" if member.endswith(".o") else "other"


def map_breakdown(map_file, ours):
    """{ours, libm, libc, libgcc, other: bytes} of the linked image's .text output section (code
    and read-only data), from the linker map: each input section by the file it came from."""
    totals: dict[str, int] = {}
    in_text, pending = False, None
    for line in Path(map_file).read_text().splitlines():
        if re.match(r"^\.\S+", line):
            in_text = line.split()[0] in (".text", ".ARM.exidx", ".ARM.extab")
            pending = None
            continue
        if not in_text:
            continue
        m = re.match(r"^ (\.\S+)\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$", line)
        if m is None and re.match(r"^ (\.\S+)$", line):
            pending = line.strip()
            continue
        if m is None and pending:
            m2 = re.match(r"^\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$", line)
            if m2:
                m = (pending, *m2.groups())
        if m is None:
            continue
        section, _, size, member = m if isinstance(m, tuple) else m.groups()
        pending = None
        if section.startswith(".vectors") or "*fill*" in member:
            continue
        owner = "ours" if Path(member.split("(")[0]).name in ours else _library(member)
        totals[owner] = totals.get(owner, 0) + int(size, 16)
    return totals


def link(objects, work, entries, image, extra=()):
    """An image of `objects` (+ extra) with --gc-sections from `entries` (the first the ELF entry);
    returns (image, map)."""
    script = work / "mps2_an386.ld"
    script.write_text(LINKER_SCRIPT)
    mapfile = image.with_suffix(".map")
    roots = [f"-Wl,--undefined={e}" for e in entries[1:]]
    run([tool("gcc"), *LDFLAGS, f"-Wl,-T,{script}", f"-Wl,-e,{entries[0]}", *roots,
         f"-Wl,-Map,{mapfile}", *objects, *extra, "-o", image, "-lm"], cwd=work)
    return image, mapfile


def control_step_entries(header: Path):
    """The control step functions NAME_control.h declares (every NAME..control_step..(...))."""
    return sorted(set(re.findall(r"^\s*int\s+(\w*control_step\w*)\s*\(", header.read_text(), re.M)))


# -- the instruction count under qemu ----------------------------------------------------------

GUEST = r"""
/* bench/embedded.py: control_step under qemu-system-arm -M mps2-an386 -icount, timed by SysTick */
#include "{p}_control.h"
#include "flexarm_rk4.h"

#define SYST_CSR (*(volatile unsigned *)0xE000E010u)
#define SYST_RVR (*(volatile unsigned *)0xE000E014u)
#define SYST_CVR (*(volatile unsigned *)0xE000E018u)
#define CPACR (*(volatile unsigned *)0xE000ED88u)

extern unsigned __stack_top, __bss_start__, __bss_end__;
int main(void);

static int semihost(int op, const void *arg)
{{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}}

static void put(const char *s) {{ semihost(0x04, s); }}

static void put_int(long v)
{{
    char buf[24];
    int i = 22;
    unsigned long u = v < 0 ? (unsigned long)-v : (unsigned long)v;
    buf[23] = 0;
    do {{
        buf[i--] = (char)('0' + u % 10);
        u /= 10;
    }} while (u);
    if (v < 0) {{
        buf[i--] = '-';
    }}
    put(buf + i + 1);
}}

static void quit(void) {{ semihost(0x18, (const void *)0x20026); for (;;) {{ }} }}

__attribute__((noreturn)) void reset_handler(void)
{{
    unsigned *p;
    CPACR |= 0xFu << 20;   /* the FPU on, before any floating-point instruction */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    for (p = &__bss_start__; p < &__bss_end__; ++p) {{
        *p = 0;
    }}
    put_int(main());
    put("\n");
    quit();
    for (;;) {{ }}
}}

void fault_handler(void) {{ put("fault\n"); quit(); }}

__attribute__((section(".vectors"), used)) void (*const vectors[16])(void) = {{
    (void (*)(void))&__stack_top, reset_handler, fault_handler, fault_handler, fault_handler,
    fault_handler, fault_handler, 0, 0, 0, 0, fault_handler, fault_handler, 0, fault_handler,
    fault_handler}};

/* n iterations of two instructions */
__attribute__((noinline)) void spin(unsigned n)
{{
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
}}

static unsigned elapsed(unsigned t0, unsigned t1) {{ return (t0 - t1) & 0xFFFFFFu; }}

static void line(const char *what, long a, long b, long c, long d, long e)
{{
    put(what); put(" "); put_int(a); put(" "); put_int(b); put(" "); put_int(c); put(" ");
    put_int(d); put(" "); put_int(e); put("\n");
}}

static const {R} gamma_paper[{P}_NP] = {{ {gamma} }};
static const int adapt_paper[{P}_NP] = {{ {adapt} }};

static const {R} lqg_theta[] = {{ {lqg_theta} }};
static const {R} lqg_K[] = {{ {lqg_K} }};
static const {R} lqg_L[] = {{ {lqg_L} }};
static const {R} lqg_A[] = {{ {lqg_A} }};
static const {R} shaper_amplitude[] = {{ {shaper_amplitude} }};
static const {R} shaper_time[] = {{ {shaper_time} }};

/* shaped: the fixed law's reference through the EI shaper */
static int run_mode(int mode, int shaped, int periods)
{{
    {p}_control_params par;
    {p}_control_state st;
    {p}_trajectory tr = {{0}};   /* zero first: no input shaper */
    {p}_measurement m;
    {p}_desired d;
    static {R} x[2 * {P}_NQ], work[5 * 2 * {P}_NQ];
    static {p}_control_work cw;   /* the controller's workspace */
    {R} u[{P}_NJ];
    long sum = 0, lo = 0x7FFFFFFF, hi = 0;
    int i, k, status = 0, calls = 0;
    /* the paper's experiments as tests/test_embedded.py runs them (tests/helpers.py's driver) */
    {p}_control_default_params(&par);
    par.mode = mode;
    par.mu = ({R})0.92;
    for (i = 0; i < 9; ++i) {{
        par.Kp[i] = 0;
        par.Kd[i] = 0;
    }}
    tr.kind = {P}_TRAJ_JOINT_QUINTIC;
    tr.move_time = 3;
    if (mode == {P}_MODE_ADAPTIVE) {{
        static const {R} kd[3] = {{ ({R})22.7, ({R})35.2, ({R})0.97 }};
        static const {R} a[3] = {{ ({R})0.785398163397448, ({R})0.785398163397448, 0 }};
        static const {R} b[3] = {{ ({R})1.37444678594553, ({R})1.37444678594553, ({R})1.0471975511966 }};
        for (i = 0; i < 3; ++i) {{
            par.Kd[4 * i] = kd[i];
            tr.start[i] = a[i];
            tr.end[i] = b[i];
        }}
        for (i = 0; i < {P}_NP; ++i) {{
            par.Gamma[i] = gamma_paper[i];
            par.adapt[i] = adapt_paper[i];
            par.alpha0[i] = adapt_paper[i] ? 0 : par.alpha0[i];
        }}
        tr.rest_time = 3;
        tr.moves = 8;
    }} else {{
        static const {R} kp[3] = {{ 420, 560, ({R})16.8 }}, kd[3] = {{ 12, 16, ({R})0.48 }};
        static const {R} a[3] = {{ ({R})-0.392699081698724, ({R})0.785398163397448, 0 }};
        static const {R} b[3] = {{ ({R})0.392699081698724, ({R})1.37444678594553, ({R})1.0471975511966 }};
        for (i = 0; i < 3; ++i) {{
            par.Kp[4 * i] = kp[i];
            par.Kd[4 * i] = kd[i];
            tr.start[i] = a[i];
            tr.end[i] = b[i];
        }}
        tr.rest_time = 0;
        tr.moves = 1;
    }}
    if (mode == {P}_MODE_LQG) {{   /* the schedule flexarm designed for this motion */
        par.lqg_entries = {lqg_entries};
        for (i = 0; i < (int)(sizeof lqg_theta / sizeof lqg_theta[0]); ++i) {{
            par.lqg_theta[i] = lqg_theta[i];
        }}
        for (i = 0; i < (int)(sizeof lqg_K / sizeof lqg_K[0]); ++i) {{
            par.lqg_K[i] = lqg_K[i];
        }}
        for (i = 0; i < (int)(sizeof lqg_L / sizeof lqg_L[0]); ++i) {{
            par.lqg_L[i] = lqg_L[i];
            par.lqg_A[i] = lqg_A[i];
        }}
    }}
    if (shaped) {{
        tr.shaper_impulses = (int)(sizeof shaper_time / sizeof shaper_time[0]);
        for (i = 0; i < tr.shaper_impulses; ++i) {{
            tr.shaper_amplitude[i] = shaper_amplitude[i];
            tr.shaper_time[i] = shaper_time[i];
        }}
    }}
    for (i = 0; i < 2 * {P}_NQ; ++i) {{
        x[i] = 0;
    }}
    for (i = 0; i < {P}_NJ; ++i) {{
        x[i] = tr.start[i];
        u[i] = 0;
    }}
    if ((status = {p}_control_init(&par, &st, tr.start)) != 0) {{
        return status;
    }}
    for (k = 0; k < periods; ++k) {{
        {R} t = ({R})k * par.dt;
        unsigned t0, t1, dt;
        {p}_measure_ideal(x, &m);
        if ((status = {p}_trajectory_point(&tr, t, &d)) != 0) {{
            break;
        }}
        t0 = SYST_CVR;
        status = {p}_control_step(&par, &st, &cw, t, &m, &d, u);
        t1 = SYST_CVR;
        if (status != 0) {{
            break;
        }}
        dt = elapsed(t0, t1);
        sum += (long)dt;
        lo = (long)dt < lo ? (long)dt : lo;
        hi = (long)dt > hi ? (long)dt : hi;
        ++calls;
        if ((status = flexarm_zoh_advance({p}_plant_dynamics, 0, t, par.dt, 10, 2 * {P}_NQ, x, u,
                                          work)) != 0) {{
            break;
        }}
    }}
    line("mode", mode + 10 * shaped, calls, sum, lo, hi);
    put("status "); put_int(status); put("\n");
    return status;
}}

int main(void)
{{
    unsigned t0, t1, t2, t3, t4, t5;
    int failed = 0;
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = 5u;   /* enabled, the processor clock, no interrupt */
    t0 = SYST_CVR;
    spin({n1});
    t1 = SYST_CVR;
    t2 = SYST_CVR;
    spin({n2});
    t3 = SYST_CVR;
    t4 = SYST_CVR;
    t5 = SYST_CVR;
    line("calibration", {n1}, (long)elapsed(t0, t1), {n2}, (long)elapsed(t2, t3), (long)elapsed(t4, t5));
    failed |= run_mode({P}_MODE_FIXED, 0, {periods});
    failed |= run_mode({P}_MODE_FIXED_FULL, 0, {periods});
    failed |= run_mode({P}_MODE_ADAPTIVE, 0, {periods});
    failed |= run_mode({P}_MODE_LQG, 0, {periods});
    failed |= run_mode({P}_MODE_FIXED, 1, {periods});
    return failed;
}}
"""
MODE_NAMES = {0: "fixed", 1: "fixed_full", 2: "adaptive", 3: "lqg"}
SHAPED = 10              # a run's code: mode + SHAPED with the input-shaped reference
LQG_BANDWIDTH = 20.0     # rad/s, the lqg run's design (flexarm.tuning.lqg)
SHAPER = {"kind": "ei", "frequencies_hz": (0.48, 4.47), "damping_ratios": (0.0, 0.02)}


def _floats(values):
    return ", ".join(f"{float(v)!r}f" for v in values)


def guest_tables(model):
    """The lqg schedule (1 entry, the paper's fixed motion at 200 Hz, ideal sensing) and an EI
    shaper of the arm's first locked and free modes, as the guest's C initialisers."""
    import numpy as np
    from flexarm.shapers import shaper_of
    from flexarm.spec.scenario import ShaperSpec, TrajectorySpec
    from flexarm.tuning import lqg, motion
    tr = TrajectorySpec(kind="task_quintic", start=(-np.pi / 8, np.pi / 4, 0.0),
                        end=(np.pi / 8, 7 * np.pi / 16, np.pi / 3), move_time=3.0)
    design = lqg.design(model, motion.joint_path(model, tr), 200.0, None, lqg.LqgWeights(LQG_BANDWIDTH))
    shaper = shaper_of(ShaperSpec(**SHAPER))
    return {"lqg_entries": len(design.poses), "lqg_theta": _floats(np.ravel(design.poses)),
            "lqg_K": _floats(np.ravel(design.K)), "lqg_L": _floats(np.ravel(design.L)),
            "lqg_A": _floats(np.ravel(design.A)), "shaper_amplitude": _floats(shaper.amplitudes),
            "shaper_time": _floats(shaper.times)}


def guest_source(kernels, periods, model, n1=1000, n2=101000):
    gamma = [0.0] * kernels.np
    adapt = [0] * kernels.np
    for name, g in zip(PAPER_ALPHA, PAPER_GAMMA):
        k = kernels.parameter_names.index(name)
        gamma[k], adapt[k] = g, 1
    return GUEST.format(p=kernels.name, P=kernels.name.upper(), R="float", periods=periods,
                        gamma=", ".join(f"{float(g)!r}f" for g in gamma),
                        adapt=", ".join(map(str, adapt)), n1=n1, n2=n2, **guest_tables(model))


def mode_values(name, out):
    """{mode name: its C value} from the runtime's FLEXARM_MODE_* (flexarm_control.h)."""
    text = (out / "flexarm_control.h").read_text() + (out / f"{name}_control.h").read_text()
    values = {}
    for mode in ("FIXED", "FIXED_FULL", "ADAPTIVE", "LQG"):
        hit = re.search(rf"#define\s+FLEXARM_MODE_{mode}\s+(\d+)", text)
        if hit:
            values[int(hit.group(1))] = mode.lower()
            values[int(hit.group(1)) + SHAPED] = mode.lower() + " + EI-shaped reference"
    return values or MODE_NAMES


def qemu_instructions(objects, out, kernels, work, periods, model):
    """Instructions per control_step call under qemu (a dict), or raises RuntimeError why not."""
    qemu = shutil.which(QEMU)
    if qemu is None:
        raise RuntimeError(f"{QEMU} is not installed ({QEMU_INSTALL})")
    machines = run([qemu, "-M", "help"]).stdout
    if QEMU_MACHINE not in machines:
        raise RuntimeError(f"this {QEMU} has no machine {QEMU_MACHINE} (qemu >= 6.0 has it)")
    guest = work / "guest.c"
    guest.write_text(guest_source(kernels, periods, model))
    obj = work / "guest.o"
    run([tool("gcc"), *CPU, "-std=c99", "-O2", "-ffunction-sections", "-I", out, "-c", guest,
         "-o", obj], cwd=work)
    image, _ = link([*objects, obj], work, ["reset_handler"], work / "guest.elf")
    cmd = [qemu, "-M", QEMU_MACHINE, "-cpu", "cortex-m4", "-nographic", "-monitor", "none",
           "-serial", "none", "-semihosting-config", "enable=on,target=native",
           "-icount", f"shift={ICOUNT_SHIFT},align=off,sleep=off", "-kernel", image]
    t0 = time.perf_counter()
    done = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=600)
    seconds = time.perf_counter() - t0
    text = done.stdout + done.stderr
    if done.returncode != 0 or "fault" in text:
        raise RuntimeError(f"qemu exited {done.returncode}: {text[-500:]}")
    lines = [line.split() for line in text.splitlines() if line.strip()]
    cal = next(row for row in lines if row[0] == "calibration")
    n1, ticks1, n2, ticks2, empty = map(int, cal[1:])
    ticks_per_insn = (ticks2 - ticks1) / (2 * (n2 - n1))
    overhead = empty / ticks_per_insn
    names = mode_values(kernels.name, out)
    modes, statuses = {}, [int(row[1]) for row in lines if row[0] == "status"]
    for row in lines:
        if row[0] == "mode":
            mode, calls, total, lo, hi = map(int, row[1:])
            if calls == 0:
                continue
            per = lambda ticks: ticks / ticks_per_insn - overhead   # noqa: E731
            modes[names.get(mode, str(mode))] = {"calls": calls, "mean": per(total / calls),
                                                 "min": per(lo), "max": per(hi)}
    if any(statuses) or not modes:
        raise RuntimeError(f"a control_step returned an error under qemu: {text[-500:]}")
    return {"modes": modes, "ticks_per_instruction": ticks_per_insn,
            "window_overhead_instructions": overhead, "seconds": seconds,
            "command": " ".join(map(str, cmd)),
            "qemu": run([qemu, "--version"]).stdout.splitlines()[0]}


# -- the benchmark -----------------------------------------------------------------------------

def reached_operations(graph, entry, kernels):
    """{kernel: n_operations} of the model kernels reachable from entry, each once."""
    reached, todo = set(), [entry]
    while todo:
        title = todo.pop()
        if title not in reached:
            reached.add(title)
            todo.extend(graph.calls.get(title, ()))
    names = {graph.name(t) for t in reached}
    return {k.name: k.n_operations for k in kernels.kernels if f"{kernels.name}_{k.name}" in names}


def bench_embedded(quick: bool = False, work: Path | None = None) -> dict:
    """The figures (a dict, also printed as a table): generated, compiled and linked in `work`
    (kept), or in a temporary folder (removed). quick: 20 control periods a mode under qemu, not
    100. Raises RuntimeError without arm-none-eabi-gcc; without qemu-system-arm the time is the
    operation count (result["method"] says which, result["simulator_missing_reason"] why)."""
    if tool("gcc") is None:
        raise RuntimeError(f"arm-none-eabi-gcc is missing: {CROSS_INSTALL}")
    if work is not None:
        return _bench_embedded(quick, Path(work))
    with tempfile.TemporaryDirectory(prefix="flexarm-embedded-") as tmp:
        return _bench_embedded(quick, Path(tmp))


def _bench_embedded(quick, work):
    import flexarm
    t_start = time.perf_counter()
    made = flexarm.generate(str(SPEC), work / "out", real="float")
    out, name, kernels = Path(made.outdir), made.model.name, made.kernels
    objects = cross_compile(out, name, work)
    sizes = text_bytes(objects)
    result = {"arm": name, "real": "float", "flags": CFLAGS, "link_flags": LDFLAGS,
              "compiler": run([tool("gcc"), "--version"]).stdout.splitlines()[0],
              "text_bytes_objects": sum(sizes.values()), "text_bytes_by_object": sizes,
              "text_budget_bytes": TEXT_BUDGET, "stack_budget_bytes": STACK_BUDGET, "notes": []}
    entries = control_step_entries(out / f"{name}_control.h")
    if not entries:
        raise RuntimeError(f"no control_step in {name}_control.h")
    graph = CallGraph()
    for ci in sorted(work.glob("*.ci")):
        graph.add_ci(ci)
    # the image of what the control step entries reach, libraries included
    try:
        image, mapfile = link(objects, work, entries, work / "control_step.elf")
    except subprocess.CalledProcessError as e:
        image = None
        result["notes"].append(f"the link with newlib failed ({e.stderr.strip()[-300:]}): the "
                               "text is the objects' alone and the library calls have no frame")
    if image is not None:
        result["text_bytes_linked"] = text_bytes([image])[image.name]
        result["text_linked_by_origin"] = map_breakdown(mapfile, {o.name for o in objects})
        disassembled = disassembly_frames(image)
        graph.add_disassembled(disassembled)
        own = stack_usage(work.glob("*.su"))
        agree = [f for f, (size, _) in own.items() if f in disassembled and disassembled[f][0] == size]
        differ = {f: {"su": size, "disassembly": disassembled[f][0]} for f, (size, _) in own.items()
                  if f in disassembled and disassembled[f][0] != size}
        result["frames_su_vs_disassembly"] = {"agree": len(agree), "differ": differ}
    else:
        result["text_bytes_linked"] = None
    judged = result["text_bytes_linked"] or result["text_bytes_objects"]
    result["text_judged_on"] = "linked" if result["text_bytes_linked"] else "objects"
    result["text_within_budget"] = judged <= TEXT_BUDGET
    # the deepest chain of each entry; the worst is the figure
    per_entry = {}
    for entry in entries:
        size, path, problems = graph.deepest(entry)
        ours, ours_path, _ = graph.deepest(entry, sources={"su"})
        per_entry[entry] = {"bytes": size, "problems": problems,
                            "chain": [{"function": graph.name(t),
                                       "bytes": graph.frames.get(t, (0,))[0],
                                       "from": graph.frames.get(t, (0, "", "none"))[2]}
                                      for t in path],
                            "bytes_without_libraries": ours,
                            "chain_without_libraries": [graph.name(t) for t in ours_path]}
    entry = max(per_entry, key=lambda e: per_entry[e]["bytes"])
    worst = per_entry[entry]
    result.update({"entry": entry, "entries": per_entry, "stack_bytes": worst["bytes"],
                   "stack_chain": [c["function"] for c in worst["chain"]],
                   "stack_frames": worst["chain"],
                   "stack_bytes_without_libraries": worst["bytes_without_libraries"],
                   "stack_within_budget": worst["bytes"] <= STACK_BUDGET and not worst["problems"],
                   "stack_method": "static frames summed along the deepest path of the call graph: "
                                   "ours from -fstack-usage/-fcallgraph-info (.su/.ci), the library "
                                   "functions' (newlib libm/libc) from the linked image's disassembly "
                                   "(push/vpush/sub sp summed, an upper bound); exception stacking "
                                   "(up to 104 B with the FPU context) and the caller's frame not "
                                   "included"})
    result["library_frames"] = [c for c in worst["chain"] if c["from"] == "disassembly"]
    result["static_bytes"] = static_bytes(out, name, work)
    operations = reached_operations(graph, entry, kernels)
    result["operations"] = sum(operations.values())
    result["operations_by_kernel"] = operations
    # the instruction count: cheap (under a second of qemu), so --quick only runs fewer periods
    reason = None
    try:
        result["instructions"] = qemu_instructions(objects, out, kernels, work,
                                                   20 if quick else 100, made.model)
    except (RuntimeError, subprocess.CalledProcessError, subprocess.TimeoutExpired) as e:
        reason = str(getattr(e, "stderr", None) or e).strip()[-400:]
    if reason is None:
        modes = result["instructions"]["modes"]
        worst_mode = max(modes, key=lambda m: modes[m]["mean"])
        result["instructions_per_control_step"] = round(modes[worst_mode]["mean"])
        result["instructions_mode"] = worst_mode
        result["method"] = (f"instructions per control_step (qemu {QEMU_MACHINE} -icount, no cycle "
                            f"model): the mean over a closed-loop run of the worst mode, {worst_mode}")
    else:
        result["instructions_per_control_step"] = None
        result["method"] = ("operation count: the sum of n_operations of the model kernels that "
                            f"control_step reaches, each once (the runtime's own arithmetic not "
                            f"counted); no simulator run: {reason}")
        result["simulator_missing_reason"] = reason
    result["simulator_install"] = QEMU_INSTALL
    result["seconds"] = time.perf_counter() - t_start
    report(result)
    return result


def report(r):
    kib = lambda b: f"{b} B ({b / 1024:.1f} KiB)"   # noqa: E731
    rows = [["text, model + controller objects", kib(r["text_bytes_objects"]),
             " + ".join(f"{k} {v}" for k, v in r["text_bytes_by_object"].items())]]
    if r.get("text_bytes_linked"):
        origin = r.get("text_linked_by_origin", {})
        rows.append(["text, linked from control_step (--gc-sections)", kib(r["text_bytes_linked"]),
                     ", ".join(f"{k} {v}" for k, v in sorted(origin.items()))])
    rows.append([f"stack, deepest chain of {r['entry']}", f"{r['stack_bytes']} B",
                 " -> ".join(f"{c['function']} {c['bytes']}" for c in r["stack_frames"])])
    rows.append(["stack, the same without the library functions",
                 f"{r['stack_bytes_without_libraries']} B",
                 " -> ".join(r["entries"][r["entry"]]["chain_without_libraries"])])
    ram = r.get("static_bytes", {})
    if ram:
        rows.append(["static memory the caller owns (the step's arrays, its state)",
                     f"{sum(ram.values())} B",
                     ", ".join(f"{r['arm']}_{k} {v}" for k, v in ram.items())])
    if r.get("instructions_per_control_step") is not None:
        for mode, v in r["instructions"]["modes"].items():
            rows.append([f"instructions per control_step, {mode} (qemu, no cycle model)",
                         f"{v['mean']:.0f}",
                         f"min {v['min']:.0f}, max {v['max']:.0f}, {v['calls']} calls"])
    rows.append(["operations of the model kernels control_step reaches", f"{r['operations']}",
                 ", ".join(f"{k} {v}" for k, v in r["operations_by_kernel"].items())])
    table(f"Embedded budget: {r['arm']}, float, Cortex-M4F ({r['compiler']}, -O2)",
          ["figure", "value", "detail"], rows)
    goal = lambda ok: "met" if ok else "NOT met"   # noqa: E731
    judged = r["text_bytes_linked"] or r["text_bytes_objects"]
    print(f"  goal: text <= {TEXT_BUDGET} B ({r['text_judged_on']}): {judged} B, "
          f"{goal(r['text_within_budget'])}")
    print(f"  goal: stack <= {STACK_BUDGET} B: {r['stack_bytes']} B, {goal(r['stack_within_budget'])}")
    for c in r["library_frames"]:
        print(f"  library frame from the disassembly: {c['function']} {c['bytes']} B")
    for p in r["entries"][r["entry"]]["problems"]:
        print(f"  stack caveat: {p}")
    check = r.get("frames_su_vs_disassembly")
    if check:
        print(f"  check: the disassembly gives the .su frame of {check['agree']} of our functions"
              + (f", differs for {check['differ']}" if check["differ"] else ""))
    print(f"  time per control_step: {r['method']}")
    if r.get("simulator_missing_reason"):
        print(f"  to count instructions: {r['simulator_install']}")
    for note in r["notes"]:
        print(f"  note: {note}")
    print(f"  took {r['seconds']:.1f} s")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="20 control periods a mode under qemu, not 100")
    parser.add_argument("--json", type=Path, help="write the result here")
    args = parser.parse_args(argv)
    result = bench_embedded(args.quick)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
