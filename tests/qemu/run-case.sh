#!/usr/bin/env bash
# One QEMU test case (tests/qemu/CMakeLists.txt sets the environment):
#   build                 cmake --preset arm -B $MARG_ARM_BUILD_DIR, then build the images
#   prepare               the binary recordings from tests/data (marg-qemu-ref prepare)
#   BOARD.CASE            run an image under qemu-system-arm and compare with the host
# Every command it runs is printed first.
set -euo pipefail
: "${MARG_QEMU_REF:?}" "${MARG_ARM_BUILD_DIR:?}" "${MARG_QEMU_WORK:?}" "${MARG_TEST_DATA:?}" "${MARG_SOURCE_DIR:?}"
mkdir -p "$MARG_QEMU_WORK"
cd "$MARG_QEMU_WORK"
rec_csv="$MARG_TEST_DATA/broad_01_first70s.csv.gz"
run() { echo "+ $*" >&2; "$@"; }

# qemu BOARD OUT_UART ARGS... : the image of BOARD with the semihosting arguments; exit status
# is the firmware's (SYS_EXIT_EXTENDED). -icount shift=0: deterministic virtual time.
qemu() {
  local board=$1 out=$2; shift 2
  local machine elf
  case $board in
    an386) machine=mps2-an386; elf=marg-an386.elf ;;
    an385) machine=mps2-an385; elf=marg-an385.elf ;;
    microbit) machine=microbit; elf=marg-microbit.elf ;;
    *) echo "unknown board $board" >&2; return 2 ;;
  esac
  local sargs="enable=on,target=native,arg=marg"
  for a in "$@"; do sargs="$sargs,arg=${a//,/,,}"; done  # QEMU escapes a comma as ",,"
  run timeout 60 qemu-system-arm -M "$machine" -nographic -monitor none -serial "file:$out" \
    -icount shift=0 -semihosting-config "$sargs" -kernel "$MARG_ARM_BUILD_DIR/$elf"
}

# recv_check UART_FILE: the PC receiver (marg-recv, when built) takes the whole stream: every
# frame good, none lost.
recv_check() {
  [ -n "${MARG_RECV:-}" ] || return 0
  local frames
  run timeout 30 "$MARG_RECV" --serial "$1" --quiet --out-all "$1.recv.csv" 2> "$1.recv.log"
  cat "$1.recv.log" >&2
  frames=$(( $(wc -l < "$1.recv.csv") - 1 ))
  grep -q "stopped (end of stream): frames=$frames .*crc_errors=0 malformed=0 bad_version=0 .*lost=0" "$1.recv.log" &&
    [ "$frames" -gt 0 ] || { echo "marg-recv did not take the stream cleanly" >&2; return 1; }
}

case $1 in
  build)
    run cmake --preset arm -S "$MARG_SOURCE_DIR" -B "$MARG_ARM_BUILD_DIR" >/dev/null
    run cmake --build "$MARG_ARM_BUILD_DIR" -j2
    ;;
  prepare)
    # The bit-exact checks (cores and node) replay moving data: 5,300 rows from row 9,400 of
    # the bundled trial, the last 256 at rest before the movement starts (row 9,656; the
    # filters initialise there), then 5,044 rows of movement. The fault cases keep the first
    # 3 s (860 rows, at rest): they check the counting, not the arithmetic.
    run "$MARG_QEMU_REF" prepare "$rec_csv" rec_3s.bin --rows 860
    run "$MARG_QEMU_REF" prepare "$rec_csv" rec_move.bin --from 9400 --rows 5300
    # Up to just past the start of the movement (row 9656) for the benchmark's smoke test.
    run "$MARG_QEMU_REF" prepare "$rec_csv" rec_bench.bin --rows 9900
    ;;
  *.node_float_vs_host|*.node_fixed_vs_host)
    # The node as the image runs it: the float core on the M4F, the fixed core without an FPU
    # (the host reference is then marg-qemu-ref-fixed, the same rig over the fixed-core node).
    b=${1%%.*}
    ref=$MARG_QEMU_REF
    case $1 in *fixed*) ref=${MARG_QEMU_REF_FIXED:?} ;; esac
    run "$ref" node rec_move.bin > "$b.node.host.bin" 2> "$b.node.host.sum"
    qemu "$b" "$b.node.uart.bin" node rec_move.bin 2> "$b.node.target.sum"
    cat "$b.node.host.sum" "$b.node.target.sum" >&2
    # Same counters line (the target's has stack_used at the end).
    cmp <(grep '^node:' "$b.node.host.sum" | cut -d' ' -f1-14) <(grep '^node:' "$b.node.target.sum" | cut -d' ' -f1-14)
    run "$ref" compare-node "$b.node.host.bin" "$b.node.uart.bin" 1
    recv_check "$b.node.uart.bin"
    ;;
  *.fault_bus_error)
    # A bus error on the LIS3MDL's output registers for 10 transfers 1 s in, and a NACK burst on
    # the LSM6DSOX: survived (the run ends normally), counted, and counted as on the host.
    b=${1%%.*}
    f1="lis3mdl:buserror@reg=0x28,from=1s,count=10"
    f2="lsm6dsox:nack@reg=0x22,from=1.5s,count=4"
    ref=$MARG_QEMU_REF
    case $b in an385|microbit) ref=${MARG_QEMU_REF_FIXED:?} ;; esac  # their node runs the fixed core
    run "$ref" node rec_3s.bin --fault "$f1" --fault "$f2" > "$b.fault.host.bin" 2> "$b.fault.host.sum"
    qemu "$b" "$b.fault.uart.bin" node rec_3s.bin --fault "$f1" --fault "$f2" 2> "$b.fault.target.sum"
    cat "$b.fault.host.sum" "$b.fault.target.sum" >&2
    cmp <(grep '^node:' "$b.fault.host.sum" | cut -d' ' -f1-14) <(grep '^node:' "$b.fault.target.sum" | cut -d' ' -f1-14)
    grep -q ' bus_errors=[1-9]' "$b.fault.target.sum" || { echo "no bus error counted" >&2; exit 1; }
    grep -q ' fault_hits=14' "$b.fault.target.sum" || { echo "not every injected fault hit" >&2; exit 1; }
    run "$ref" compare-node "$b.fault.host.bin" "$b.fault.uart.bin" 1
    recv_check "$b.fault.uart.bin"
    ;;
  *.fixed_core_bitexact)
    b=${1%%.*}
    run "$MARG_QEMU_REF" core fixed rec_move.bin > "$b.fixed.host.txt"
    qemu "$b" "$b.fixed.uart.txt" fixed rec_move.bin
    run cmp "$b.fixed.host.txt" "$b.fixed.uart.txt"
    echo "fixed core: $(wc -l < "$b.fixed.host.txt") rows bit-identical on $b" >&2
    ;;
  *.float_core_vs_host)
    b=${1%%.*}
    run "$MARG_QEMU_REF" core float rec_move.bin > "$b.float.host.txt"
    qemu "$b" "$b.float.uart.txt" float rec_move.bin
    # Not bit-exact: the host's vectorised Eigen rounds differently, and over movement the two
    # trajectories drift apart by rounding (the largest |dq| is printed).
    run "$MARG_QEMU_REF" compare-float "$b.float.host.txt" "$b.float.uart.txt" 1e-4
    ;;
  m0.fixed_core_no_soft_float)
    # docs/fixed-point.md: the fixed core is integers only. Its M0 objects must call no
    # soft-float helper (__aeabi_f*/d*, the int/float conversions, the float compares) and no
    # libm function; the integer division and 64-bit multiply helpers are expected.
    objs=$(ls "$MARG_ARM_BUILD_DIR"/CMakeFiles/marg_cm_fw_m0.dir/firmware/core/src/agof_fixed*.obj)
    [ -n "$objs" ] || { echo "no M0 fixed-core objects in $MARG_ARM_BUILD_DIR" >&2; exit 1; }
    und=$(for o in $objs; do arm-none-eabi-nm -u "$o"; done | awk '{print $NF}' | sort -u)
    echo "undefined symbols of the M0 fixed core:" $und >&2
    bad=$(printf '%s\n' $und | grep -E '^__aeabi_(f|d|c[fd])|^__aeabi_[a-z0-9]*2[fd]$|^(sqrt|sqrtf|fabs|fabsf|floor|floorf|ceil|ceilf|lround|lroundf|llround|cos|cosf|sin|sinf|atan2|atan2f|exp|expf|log|logf|pow|powf)$' || true)
    if [ -n "$bad" ]; then echo "floating-point helpers called by the fixed core: $bad" >&2; exit 1; fi
    ;;
  *.bench_smoke)
    # tools/bench-cortexm's path: the tick → instruction check exact to the timer's resolution
    # (one SysTick tick, 40 instructions at mps2's 25 MHz: where the first read falls within a
    # tick moves with the code's layout: one tick either way), both cores measured.
    b=${1%%.*}
    qemu "$b" "$b.bench.txt" bench rec_bench.bin 200
    cat "$b.bench.txt" >&2
    grep -Eq '^calibration,.*,expected=2000000,measured=(1999960|2000000|2000040)$' "$b.bench.txt"
    grep -Eq '^bench,.*,agof-float,200,[1-9][0-9]*$' "$b.bench.txt"
    grep -Eq '^bench,.*,agof-float-no-mag-offset,200,[1-9][0-9]*$' "$b.bench.txt"
    grep -Eq '^bench,.*,agof-fixed,200,[1-9][0-9]*$' "$b.bench.txt"
    grep -Eq '^bench,.*,gda-xio,200,[1-9][0-9]*$' "$b.bench.txt"
    ;;
  *.float_core_bitexact_scalar)
    # Against the host's float core built with scalar Eigen: bit for bit (see qemu_ref_novec.cpp).
    b=${1%%.*}
    run "$MARG_QEMU_REF_NOVEC" rec_move.bin > "$b.float.scalar.txt"
    qemu "$b" "$b.floatx.uart.txt" float rec_move.bin
    run "$MARG_QEMU_REF" compare-float "$b.float.scalar.txt" "$b.floatx.uart.txt" 0
    run cmp "$b.float.scalar.txt" "$b.floatx.uart.txt"
    ;;
  *) echo "unknown case $1" >&2; exit 2 ;;
esac
