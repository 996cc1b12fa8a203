#!/usr/bin/env bash
# The project's whole test command (README and CI both run `bash tests/run.sh`):
#   1. cargo fmt --check
#   2. cargo clippy --workspace --all-targets -- -D warnings
#   3. cargo run --release -- package      (builds fmu/VibratingValve.fmu, the FMI 3.0
#      fmu/VibratingValve-fmi3.fmu and the cross-check tree cross-check/fmus)
#   4. cargo test --release --workspace
#   4a. the FMU's Co-Simulation suites (FMI 2.0 and 3.0) again with a 1 m line on
#      (VV_TEST_LINE, the variant of crates/test-support/src/variant.rs): every suite with
#      Zielke friction, the state, hostile and random suites with the other two as well
#   4b. the integration and conformance suites (tests/*.rs, which load the real .so)
#       again under valgrind memcheck: zero errors and zero definitely-lost bytes
#   5. every platform: cargo run --release -- package --all-platforms installs the cross
#      toolchains where missing (tools/platforms/setup.sh: apt-get, a venv with zig),
#      builds the library for linux64 (glibc 2.17), win64 and aarch64-linux and writes the
#      complete FMUs; tools/platforms/test.sh checks each binary's exports and imports and
#      runs them natively, under wine and under qemu (tools/platforms/README.md)
#   6. the Python tests of the FMU (tests/python), now with the FMU as it ships, in the
#      venv target/test-venv, created from tests/python/requirements.txt when absent or
#      out of date; those marked `line` again with a line on (VV_TEST_LINE).
#   7. the study package (python/, vv-study) in the venv target/study-venv, with its
#      native backend (crates/py) linted and built into it by maturin, and its tests.
# Any failure stops the script with a non-zero exit code.
#
# Environment: PYTHON (default python3) is the interpreter the venv is made from.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

STEP="start"
step() {
    STEP="$*"
    printf '\n==> %s\n' "$STEP"
}
on_exit() {
    local rc=$?
    if [ "$rc" -ne 0 ]; then
        printf '\nrun.sh: FAILED in step "%s" (exit code %d)\n' "$STEP" "$rc" >&2
    fi
}
trap on_exit EXIT

step "cargo fmt --check"
cargo fmt --check

step "cargo clippy --workspace --all-targets -- -D warnings"
cargo clippy --workspace --all-targets -- -D warnings

step "cargo run --release -- package"
cargo run --release -- package
for made in fmu/VibratingValve.fmu fmu/VibratingValve-fmi3.fmu cross-check/fmus; do
    if [ ! -e "$made" ]; then
        echo "error: 'cargo run --release -- package' did not produce $made" >&2
        exit 1
    fi
done

step "cargo test --release --workspace"
cargo test --release --workspace

step "the FMU suites with a line (VV_TEST_LINE)"
FMU_SUITES=(fmu_state bad_input robustness conformance random_calls state_machine concurrency
    physics_edges importer tolerance_floor derivatives pump_ripple bit_identity model_exchange
    fmi3 fmi3_state_machine random_calls_fmi3)
VV_TEST_LINE=2 cargo test --release "${FMU_SUITES[@]/#/--test=}"
for friction in 0 1; do
    VV_TEST_LINE=$friction cargo test --release --test=fmu_state --test=bad_input \
        --test=robustness --test=random_calls --test=random_calls_fmi3
done

step "valgrind memcheck on the integration suites"
if ! command -v valgrind >/dev/null 2>&1; then
    echo "valgrind is not installed; installing it with apt-get"
    if ! { apt-get update -qq && apt-get install -y -qq valgrind; } >/dev/null 2>&1; then
        echo "error: valgrind is needed for the memory-safety step and could not be installed" >&2
        exit 1
    fi
fi
# The executables of the integration tests (target kind "test"), as cargo built them.
mapfile -t SUITES < <(cargo test --release --workspace --no-run --message-format=json 2>/dev/null | python3 -c '
import json, sys
for line in sys.stdin:
    try:
        m = json.loads(line)
    except ValueError:
        continue
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["kind"] == ["test"]:
        print(m["executable"])
')
if [ "${#SUITES[@]}" -eq 0 ]; then
    echo "error: found no integration test executables to run under valgrind" >&2
    exit 1
fi
for exe in "${SUITES[@]}"; do
    echo "valgrind: $(basename "$exe")"
    # The slow random-sequence and long robustness cases run natively above (the random
    # FMI call sequences, tests/random_calls.rs for FMI 2.0 and random_calls_fmi3.rs for
    # FMI 3.0, at 96 each); under valgrind a reduced proptest count keeps the step within
    # minutes (16 sequences each: 7.5 s for the FMI 3.0 suite).
    PROPTEST_CASES="${VALGRIND_PROPTEST_CASES:-16}" valgrind --error-exitcode=1 --leak-check=full \
        --errors-for-leak-kinds=definite --show-leak-kinds=definite --quiet \
        "$exe" --test-threads=2 -q
done
# With a line (Zielke friction): the hostile and the random suites, fewer sequences.
for exe in "${SUITES[@]}"; do
    case "$(basename "$exe")" in
    bad_input-* | random_calls-* | random_calls_fmi3-*)
        echo "valgrind with a line: $(basename "$exe")"
        VV_TEST_LINE=2 PROPTEST_CASES="${VALGRIND_LINE_PROPTEST_CASES:-8}" valgrind \
            --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite \
            --show-leak-kinds=definite --quiet "$exe" --test-threads=2 -q
        ;;
    esac
done

step "cargo run --release -- package --all-platforms"
# The cross toolchains come from Debian's packages: elsewhere the step is skipped, saying so,
# except in CI (CI=true), which runs on Debian and must run it.
if command -v apt-get >/dev/null 2>&1 || [ -n "${CI:-}" ]; then
    cargo run --release -- package --all-platforms

    step "tools/platforms/test.sh (exports, imports, runs under wine and qemu, state portability)"
    bash tools/platforms/test.sh
else
    echo "SKIPPED: no apt-get: the other platforms are built and tested on Debian only (tools/platforms/README.md)"
fi

step "Python test environment (target/test-venv)"
PYTHON="${PYTHON:-python3}"
VENV="target/test-venv"
REQ="tests/python/requirements.txt"
# The venv keeps a copy of the requirements it was made from and the version of
# the interpreter; it is rebuilt when either differs (or an install was cut short).
STAMP_REQ="$VENV/requirements.installed.txt"
STAMP_PY="$VENV/python-version.installed.txt"
PY_VERSION="$("$PYTHON" -c 'import sys; print(sys.version)')"
if [ -x "$VENV/bin/python" ] && [ -f "$STAMP_REQ" ] && cmp -s "$REQ" "$STAMP_REQ" \
    && [ -f "$STAMP_PY" ] && [ "$(cat "$STAMP_PY")" = "$PY_VERSION" ]; then
    echo "target/test-venv is up to date with $REQ"
else
    echo "creating target/test-venv from $REQ"
    rm -rf "$VENV"
    mkdir -p target
    if ! "$PYTHON" -m venv "$VENV"; then
        echo "error: '$PYTHON -m venv $VENV' failed (on Debian: apt-get install python3-venv)" >&2
        exit 1
    fi
    # a newer pip is nice to have, not required: warn and go on if it fails
    if ! "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --upgrade pip; then
        echo "warning: could not upgrade pip in $VENV; using the bundled pip" >&2
    fi
    if ! "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQ"; then
        echo "error: pip install -r $REQ failed; removing the incomplete $VENV" >&2
        rm -rf "$VENV"
        exit 1
    fi
    # stamps last, so that an interrupted install is redone next time
    printf '%s\n' "$PY_VERSION" >"$STAMP_PY"
    cp "$REQ" "$STAMP_REQ"
fi

step "pytest tests/python"
"$VENV/bin/python" -m pytest -q -p no:cacheprovider tests/python

# The tests marked `line` again with a 1 m line (tests/python/variant.py), each friction.
step "pytest tests/python with a line (VV_TEST_LINE, -m line)"
for friction in 2 0; do
    VV_TEST_LINE=$friction "$VENV/bin/python" -m pytest -q -p no:cacheprovider -m line tests/python
done

# 7. The study package (python/, vv-study) with its native backend (crates/py, the
#    extension vv_native): the venv target/study-venv from python/requirements.txt (which
#    pins maturin) and python/pyproject.toml, with the same stamps as target/test-venv; the
#    extension linted with its Python feature, built by maturin into the venv, and
#    pytest python/tests, where VV_REQUIRE_NATIVE=1 makes a missing extension a failure.
step "Study environment (target/study-venv)"
STUDY_VENV="target/study-venv"
STUDY_FILES=(python/requirements.txt python/pyproject.toml)
STUDY_STAMP="$STUDY_VENV/inputs.installed.txt"
STUDY_INPUTS="$(printf '%s\n' "$PY_VERSION"; cat "${STUDY_FILES[@]}")"
if [ -x "$STUDY_VENV/bin/python" ] && [ -f "$STUDY_STAMP" ] && [ "$(cat "$STUDY_STAMP")" = "$STUDY_INPUTS" ]; then
    echo "$STUDY_VENV is up to date with ${STUDY_FILES[*]}"
else
    echo "creating $STUDY_VENV from ${STUDY_FILES[*]}"
    rm -rf "$STUDY_VENV"
    if ! "$PYTHON" -m venv "$STUDY_VENV"; then
        echo "error: '$PYTHON -m venv $STUDY_VENV' failed (on Debian: apt-get install python3-venv)" >&2
        exit 1
    fi
    if ! "$STUDY_VENV/bin/python" -m pip install --quiet --disable-pip-version-check --upgrade pip; then
        echo "warning: could not upgrade pip in $STUDY_VENV; using the bundled pip" >&2
    fi
    if ! "$STUDY_VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
        -r python/requirements.txt -e python; then
        echo "error: installing the study package failed; removing the incomplete $STUDY_VENV" >&2
        rm -rf "$STUDY_VENV"
        exit 1
    fi
    printf '%s\n' "$STUDY_INPUTS" >"$STUDY_STAMP"
fi

step "cargo clippy -p vv-py --features python (the extension's Python glue)"
PYO3_PYTHON="$PWD/$STUDY_VENV/bin/python" cargo clippy -p vv-py --features python --all-targets -- -D warnings

step "maturin develop --release -m crates/py/Cargo.toml (vv_native into $STUDY_VENV)"
VIRTUAL_ENV="$PWD/$STUDY_VENV" "$STUDY_VENV/bin/maturin" develop --release --quiet -m crates/py/Cargo.toml

step "pytest python/tests (vv-study on the native backend)"
VV_REQUIRE_NATIVE=1 "$STUDY_VENV/bin/python" -m pytest -q -p no:cacheprovider python/tests

STEP="summary"
echo
echo "run.sh: OK: cargo fmt, cargo clippy, package, cargo test, valgrind, every platform, the Python FMU tests and the study package's tests all passed"
