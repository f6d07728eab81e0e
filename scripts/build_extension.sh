#!/usr/bin/env bash
# Build the ARAP Morph extension packages, one per platform, with scipy and pytetwild bundled as
# wheels (Blender ships numpy but not scipy), cholespy when the platform has a wheel (an
# optional speed-up of the sparse solves; without it the core uses SciPy's SuperLU), and numba +
# llvmlite (the compiled per-frame pass, 3-7x faster right-hand sides; without them the core
# runs its numpy path).
#
#   bash scripts/build_extension.sh            # all platforms -> dist/arap_morph-<ver>-<platform>.zip
#   PLATFORMS="linux-x64" bash scripts/build_extension.sh
#   bash scripts/build_extension.sh --dev      # one platform-independent zip without wheels
#                                              # (uses the scipy/pytetwild of the running Python)
#
# Wheels are fetched with `pip download --only-binary=:all:` into wheels/<platform>/ (gitignored,
# reused on the next run) and never committed. A platform without a pytetwild wheel is still built:
# the add-on then runs Morph Meshes in Surface mode and says so in the UI.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
PY=${PYTHON:-.venv/bin/python}
SCIPY_VERSION=${SCIPY_VERSION:-1.17.1}
PYTETWILD_VERSION=${PYTETWILD_VERSION:-0.4.2}
CHOLESPY_VERSION=${CHOLESPY_VERSION:-2.2.0}
NUMBA_VERSION=${NUMBA_VERSION:-0.68.1}
LLVMLITE_VERSION=${LLVMLITE_VERSION:-0.50.0}
PLATFORMS=${PLATFORMS:-"linux-x64 windows-x64 macos-arm64"}
OUT=${OUT:-dist}

CLI=$("$PY" - <<'EOF'
import glob, importlib.util, os
spec = importlib.util.find_spec("bpy")
if spec is None:
    raise SystemExit("error: the bpy module (pip install bpy==5.0.1) is needed for blender_ext.py")
hits = sorted(glob.glob(os.path.join(os.path.dirname(spec.origin), "*", "scripts", "addons_core",
                                     "bl_pkg", "cli", "blender_ext.py")))
print(hits[-1])
EOF
)

"$PY" "$CLI" validate "$ROOT"
mkdir -p "$OUT"

if [ "${1:-}" = "--dev" ]; then
  "$PY" "$CLI" build --source-dir "$ROOT" --output-dir "$OUT"
  exit 0
fi

# pip platform tags for each Blender platform (several tags: pip takes any compatible wheel)
pip_platforms() {
  case "$1" in
    linux-x64)   echo "manylinux_2_28_x86_64 manylinux_2_27_x86_64 manylinux_2_17_x86_64 manylinux2014_x86_64" ;;
    linux-arm64) echo "manylinux_2_28_aarch64 manylinux_2_17_aarch64 manylinux2014_aarch64" ;;
    windows-x64) echo "win_amd64" ;;
    macos-arm64) echo "macosx_15_0_arm64 macosx_14_0_arm64 macosx_13_0_arm64 macosx_12_0_arm64 macosx_11_0_arm64" ;;
    macos-x64)   echo "macosx_15_0_x86_64 macosx_14_0_x86_64 macosx_12_0_x86_64 macosx_10_15_x86_64 macosx_10_9_x86_64" ;;
    *) echo "error: unknown platform $1" >&2; exit 2 ;;
  esac
}

fetch() {  # fetch <platform> <requirement>; returns non-zero when there is no wheel
  local plat=$1 req=$2 args=()
  for tag in $(pip_platforms "$plat"); do args+=(--platform "$tag"); done
  "$PY" -m pip download --quiet --disable-pip-version-check --no-deps --only-binary=:all: \
    --python-version 3.11 --implementation cp --abi cp311 --abi abi3 --abi none "${args[@]}" \
    -d "wheels/$plat" "$req"
}

declare -a BUILT_PLATFORMS=()
SURFACE_ONLY=""
for plat in $PLATFORMS; do
  mkdir -p "wheels/$plat"
  if ! ls "wheels/$plat"/scipy-"$SCIPY_VERSION"-*.whl >/dev/null 2>&1; then
    echo "fetching scipy $SCIPY_VERSION for $plat"
    fetch "$plat" "scipy==$SCIPY_VERSION" || { echo "error: no scipy wheel for $plat" >&2; exit 1; }
  fi
  if ! ls "wheels/$plat"/pytetwild-"$PYTETWILD_VERSION"-*.whl >/dev/null 2>&1; then
    echo "fetching pytetwild $PYTETWILD_VERSION for $plat"
    if ! fetch "$plat" "pytetwild==$PYTETWILD_VERSION" 2>/dev/null; then
      echo "note: no pytetwild $PYTETWILD_VERSION wheel for $plat: that package works in Surface mode only"
      SURFACE_ONLY="$SURFACE_ONLY $plat"
    fi
  fi
  if ! ls "wheels/$plat"/cholespy-"$CHOLESPY_VERSION"-*.whl >/dev/null 2>&1; then
    echo "fetching cholespy $CHOLESPY_VERSION for $plat"
    fetch "$plat" "cholespy==$CHOLESPY_VERSION" 2>/dev/null \
      || echo "note: no cholespy $CHOLESPY_VERSION wheel for $plat: that package uses SciPy's SuperLU"
  fi
  if ! ls "wheels/$plat"/numba-"$NUMBA_VERSION"-*.whl "wheels/$plat"/llvmlite-"$LLVMLITE_VERSION"-*.whl \
      >/dev/null 2>&1; then
    echo "fetching numba $NUMBA_VERSION and llvmlite $LLVMLITE_VERSION for $plat"
    if ! { fetch "$plat" "numba==$NUMBA_VERSION" && fetch "$plat" "llvmlite==$LLVMLITE_VERSION"; } 2>/dev/null; then
      echo "note: no numba/llvmlite wheels for $plat: that package runs the numpy per-frame path"
      rm -f wheels/"$plat"/numba-"$NUMBA_VERSION"-*.whl wheels/"$plat"/llvmlite-"$LLVMLITE_VERSION"-*.whl
    fi
  fi
  BUILT_PLATFORMS+=("$plat")
done

# Stage a copy of the source with the wheels and a manifest that lists platforms and wheels.
STAGE=build/extension_stage
rm -rf "$STAGE"
mkdir -p "$STAGE/wheels"
git ls-files -z --cached --others --exclude-standard -- __init__.py blender_manifest.toml \
    arap_morph_addon operators core LICENSE* 2>/dev/null | xargs -0 -I{} cp --parents {} "$STAGE"/
for plat in "${BUILT_PLATFORMS[@]}"; do
  cp wheels/"$plat"/scipy-"$SCIPY_VERSION"-*.whl "$STAGE/wheels/" 2>/dev/null || true
  cp wheels/"$plat"/pytetwild-"$PYTETWILD_VERSION"-*.whl "$STAGE/wheels/" 2>/dev/null || true
  cp wheels/"$plat"/cholespy-"$CHOLESPY_VERSION"-*.whl "$STAGE/wheels/" 2>/dev/null || true
  cp wheels/"$plat"/numba-"$NUMBA_VERSION"-*.whl "$STAGE/wheels/" 2>/dev/null || true
  cp wheels/"$plat"/llvmlite-"$LLVMLITE_VERSION"-*.whl "$STAGE/wheels/" 2>/dev/null || true
done
"$PY" - "$STAGE" "${BUILT_PLATFORMS[@]}" <<'EOF'
import os, sys
stage, platforms = sys.argv[1], sys.argv[2:]
wheels = sorted(f"./wheels/{w}" for w in os.listdir(os.path.join(stage, "wheels")) if w.endswith(".whl"))
path = os.path.join(stage, "blender_manifest.toml")
lines = open(path, encoding="utf-8").read().splitlines()
# top-level keys must precede the first [table]
first_table = next(i for i, l in enumerate(lines) if l.startswith("["))
extra = ["platforms = [" + ", ".join(f'"{p}"' for p in platforms) + "]",
         "wheels = [", *[f'  "{w}",' for w in wheels], "]", ""]
lines[first_table:first_table] = extra
open(path, "w", encoding="utf-8").write("\n".join(lines) + "\n")
print(f"staged {len(wheels)} wheels for {', '.join(platforms)}")
EOF
"$PY" "$CLI" validate "$STAGE"
"$PY" "$CLI" build --source-dir "$STAGE" --output-dir "$OUT" --split-platforms
ls -l "$OUT"/arap_morph-*.zip
if [ -n "$SURFACE_ONLY" ]; then
  echo "Surface mode only (no pytetwild wheel):$SURFACE_ONLY"
fi
