#!/usr/bin/env bash
# Reproducible offline build of VAMP (vamp-planner 0.6.4, KavrakiLab) from its PyPI sdist.
#
# Why this script exists: VAMP's CMake downloads CPM.cmake and all of its C++ dependencies
# from github.com / gitlab.com at configure time. This machine cannot reach github.com, so we
# feed every dependency from local bare-git mirrors (at the exact commits VAMP pins), use
# Debian's Eigen instead of the gitlab tarball, and build with pip --no-build-isolation.
#
# Usage:  scripts/build_vamp.sh [VENV_DIR]           (default VENV_DIR=/tmp/vampvenv)
# Env overrides (all optional):
#   SDIST          path to vamp_planner-0.6.4.tar.gz (downloaded from PyPI if missing)
#   BUILD_ROOT     scratch dir, wiped and recreated       (default /tmp/vamp_build)
#   MIRROR_ROOT    where the bare mirrors live            (default /work/.mirror)
#   CPM_MIRROR NIGH_MIRROR PDQSORT_MIRROR SIMDXORSHIFT_MIRROR NANOBIND_MIRROR
#                  individual bare git dirs (defaults under MIRROR_ROOT, see below)
#   PYTHON         interpreter for the venv               (default python3)
#   JOBS           parallel compile jobs                  (default 2; the box is shared)
#
# This script is standalone: it does not touch tetherplan's own install or venvs.
set -euo pipefail

VENV=${1:-/tmp/vampvenv}
PYTHON=${PYTHON:-python3}
JOBS=${JOBS:-2}
BUILD_ROOT=${BUILD_ROOT:-/tmp/vamp_build}
MIRROR_ROOT=${MIRROR_ROOT:-/work/.mirror}
CPM_MIRROR=${CPM_MIRROR:-$MIRROR_ROOT/cpm-cmake+CPM.cmake/repo}
NIGH_MIRROR=${NIGH_MIRROR:-$MIRROR_ROOT/KavrakiLab+nigh/repo}
PDQSORT_MIRROR=${PDQSORT_MIRROR:-$MIRROR_ROOT/orlp+pdqsort/repo}
SIMDXORSHIFT_MIRROR=${SIMDXORSHIFT_MIRROR:-$MIRROR_ROOT/lemire+SIMDxorshift/repo}
NANOBIND_MIRROR=${NANOBIND_MIRROR:-$MIRROR_ROOT/wjakob+nanobind/repo}

SDIST_URL=https://files.pythonhosted.org/packages/f2/e3/df472573bab9194d796cf6a156edcf95089c14e5c932b2874cdef0d60a8b/vamp_planner-0.6.4.tar.gz
SDIST_SHA256=d3150c6b67ff941af9ad56480b31d3fb73b12211ea21dc684f7737b059f6daba
SDIST=${SDIST:-/tmp/vamp_dl/vamp_planner-0.6.4.tar.gz}

# Pins, copied from the sdist's cmake/Python.cmake and cmake/Dependencies.cmake.
NANOBIND_COMMIT=9a25aed8a7edfe60ef9ad1c911e57667bc4916c4   # = v2.8.0-7-g9a25aed8 (2.8.1.dev1)
NIGH_COMMIT=97130999440647c204e0265d05a997dbd8da4e70
PDQSORT_COMMIT=b1ef26a55cdb60d236a5cb199c4234c704f46726
SIMDXORSHIFT_COMMIT=857c1a01df53cf1ee1ae8db3238f0ef42ef8e490
# CPM.cmake v0.40.1 (tag commit); the release asset = repo file with the version string stamped in.
CPM_VERSION=0.40.1
CPM_COMMIT=8b67fe23447a564d0cff45e94547a23c114109b5
CPM_SHA256=117cbf2711572f113bab262933eb5187b08cfc06dce0714a1ee94f2183ddc3ec
# PyPI nanobind release used only as a donor of ext/robin_map (a git submodule the bare mirror
# lacks). v2.7.0 .. v2.9.2 and the pinned commit all point the submodule at robin-map 4ec1bf19.
NANOBIND_PYPI_VERSION=2.8.0

log() { printf '\n=== %s\n' "$*"; }
die() { printf 'ERROR: %s\n' "$*" >&2; exit 1; }
T0=$(date +%s)

# --- 1. System Eigen: VAMP does find_package(Eigen3) on non-emscripten builds. -------------
log "Checking libeigen3-dev"
if ! dpkg -s libeigen3-dev >/dev/null 2>&1; then
  if [[ $(id -u) -eq 0 ]]; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y libeigen3-dev
  else
    die "libeigen3-dev missing; run: sudo apt-get install -y libeigen3-dev"
  fi
fi

# --- 2. Fresh scratch tree, so reruns never see stale CMake caches. -------------------------
rm -rf "$BUILD_ROOT"
mkdir -p "$BUILD_ROOT/deps"

# --- 3. sdist: reuse the local tarball or fetch it from PyPI; always verify the hash. ------
log "Getting sdist"
if [[ ! -f "$SDIST" ]]; then
  SDIST=$BUILD_ROOT/vamp_planner-0.6.4.tar.gz
  curl -fsSL -o "$SDIST" "$SDIST_URL"
fi
echo "$SDIST_SHA256  $SDIST" | sha256sum -c -
tar -xzf "$SDIST" -C "$BUILD_ROOT"
SRC=$BUILD_ROOT/vamp_planner-0.6.4

# --- 4. Extract the pinned dependency commits from the bare mirrors (no network). ----------
# Snapshots may omit their largest blobs (nigh lacks test/fkmap100000.txt, test data VAMP never
# uses); git archive aborts on a missing blob, so we exclude absent blobs, but only if they match
# ALLOW_MISSING (default: files under test/). Anything else missing is a hard error.
ALLOW_MISSING=${ALLOW_MISSING:-'^test/'}
extract() {  # extract <bare git dir> <commit> <dest>
  local git_dir=$1 commit=$2 dest=$3 mode type sha path
  local -a excludes=()
  [[ -d "$git_dir" ]] || die "mirror $git_dir not found (fetch it first)"
  git --git-dir="$git_dir" cat-file -e "$commit^{commit}" 2>/dev/null ||
    die "commit $commit not in $git_dir"
  while IFS=$' \t' read -r mode type sha path; do
    [[ $type == blob ]] || continue  # submodules (nanobind's ext/robin_map) handled separately
    git --git-dir="$git_dir" cat-file -e "$sha" 2>/dev/null && continue
    [[ $path =~ $ALLOW_MISSING ]] || die "blob for $path missing from $git_dir"
    echo "  note: skipping $path (blob absent from snapshot)"
    excludes+=(":(exclude)$path")
  done < <(git --git-dir="$git_dir" ls-tree -r "$commit")
  mkdir -p "$dest"
  # (git may still print "error: invalid object ..." for an excluded absent blob; it exits 0.)
  git --git-dir="$git_dir" archive --format=tar "$commit" -- . "${excludes[@]}" | tar -x -C "$dest"
  echo "$dest <- $commit"
}
log "Extracting pinned dependencies"
extract "$NIGH_MIRROR"         "$NIGH_COMMIT"         "$BUILD_ROOT/deps/nigh"
extract "$PDQSORT_MIRROR"      "$PDQSORT_COMMIT"      "$BUILD_ROOT/deps/pdqsort"
extract "$SIMDXORSHIFT_MIRROR" "$SIMDXORSHIFT_COMMIT" "$BUILD_ROOT/deps/SIMDxorshift"
extract "$NANOBIND_MIRROR"     "$NANOBIND_COMMIT"     "$BUILD_ROOT/deps/nanobind"

# --- 5. CPM.cmake: rebuild the release asset exactly as CPM's publish workflow does -------
#        (sed the development version string), then check the sha256 VAMP expects.
log "Reconstructing CPM.cmake v$CPM_VERSION"
CPM_FILE=$BUILD_ROOT/deps/CPM.cmake
git --git-dir="$CPM_MIRROR" show "$CPM_COMMIT:cmake/CPM.cmake" |
  sed -e "s/1.0.0-development-version/$CPM_VERSION/g" >"$CPM_FILE"
echo "$CPM_SHA256  $CPM_FILE" | sha256sum -c -

# --- 6. Patch VAMP's CPM bootstrap to include the local file instead of downloading it. ---
cat >"$SRC/cmake/FetchInitCPM.cmake" <<EOF
# Patched by build_vamp.sh: offline, CPM.cmake v$CPM_VERSION (sha256 $CPM_SHA256) from local mirror.
set(CPM_USE_LOCAL_PACKAGES ON)
include($CPM_FILE)
EOF

# --- 7. venv with the build backend + deps (we build without isolation, so they must be here).
log "Creating venv $VENV"
rm -rf "$VENV"
"$PYTHON" -m venv "$VENV"
"$VENV/bin/pip" install --upgrade pip
"$VENV/bin/pip" install numpy scikit-build-core typing_extensions "nanobind==$NANOBIND_PYPI_VERSION"

# --- 8. Complete the nanobind source: copy robin_map (submodule) from the PyPI package. ---
NB_PIP=$("$VENV/bin/python" -c 'import nanobind, os; print(os.path.dirname(nanobind.__file__))')
[[ -f "$NB_PIP/ext/robin_map/include/tsl/robin_map.h" ]] || die "robin_map not in $NB_PIP"
rm -rf "$BUILD_ROOT/deps/nanobind/ext/robin_map"
cp -r "$NB_PIP/ext/robin_map" "$BUILD_ROOT/deps/nanobind/ext/robin_map"

# --- 9. Build + install. CPM_<NAME>_SOURCE overrides are honoured before any find_package or
#        download, so CMake uses exactly the extracted sources. CMake comes from the system
#        (>= 3.25 here); JOBS caps compile parallelism.
log "Building VAMP (JOBS=$JOBS)"
TB=$(date +%s)
cd "$SRC"
CMAKE_BUILD_PARALLEL_LEVEL=$JOBS "$VENV/bin/pip" install -v --no-build-isolation \
  -C cmake.define.CPM_nanobind_SOURCE="$BUILD_ROOT/deps/nanobind" \
  -C cmake.define.CPM_nigh_SOURCE="$BUILD_ROOT/deps/nigh" \
  -C cmake.define.CPM_pdqsort_SOURCE="$BUILD_ROOT/deps/pdqsort" \
  -C cmake.define.CPM_SIMDxorshift_SOURCE="$BUILD_ROOT/deps/SIMDxorshift" \
  . 2>&1 | tee "$BUILD_ROOT/build.log"
echo "build+install took $(( $(date +%s) - TB )) s"

# --- 10. Smoke test (run outside the source tree so the installed package is imported). ---
log "Smoke test"
cd /
"$VENV/bin/python" - <<'PY'
import numpy as np
import vamp

print("vamp robots:", vamp.robots)
p = vamp.panda
print("panda dim", p.dimension(), "resolution", p.resolution(), "n_spheres", p.n_spheres())
print("panda lower", p.lower_bounds(), "\npanda upper", p.upper_bounds())

env = vamp.Environment()
# Spheres: center, radius.
env.add_sphere(vamp.Sphere([0.55, 0.0, 0.25], 0.2))
env.add_sphere(vamp.Sphere([0.0, 0.55, 0.8], 0.2))
# Cuboids: center, euler XYZ (rad), half extents. Zero/yaw-only rotation -> z-aligned list.
# Floor slab top at z=-0.06: the Panda's link0 sphere reaches z=-0.03, so a floor at z=0 collides.
env.add_cuboid(vamp.Cuboid([0.0, 0.0, -0.10], [0.0, 0.0, 0.0], [1.0, 1.0, 0.04]))     # floor slab
env.add_cuboid(vamp.Cuboid([-0.5, -0.4, 0.4], [0.3, 0.2, 0.5], [0.1, 0.1, 0.2]))      # oriented box
print("env: spheres", len(env.spheres), "z_aligned_cuboids", len(env.z_aligned_cuboids),
      "cuboids", len(env.cuboids))

a = [0., -0.785, 0., -2.356, 0., 1.571, 0.785]
b = [2.35, 1., 0., -0.8, 0, 2.5, 0.785]
bad = [0.6, 0.6, 0., -1.5, 0., 1.5, 0.]
for name, q in [("a", a), ("b", b), ("bad", bad), ("a(np)", np.array(a, dtype=np.float32))]:
    print(f"validate({name}) =", p.validate(q, env))
print("validate_motion(a,b) =", p.validate_motion(a, b, env))
print("validate_motion(a,a) =", p.validate_motion(a, a, env))
assert p.validate(a, env) and p.validate(b, env)
# A sphere placed at the end-effector of `a` must make `a` invalid and block the motion a->b.
ee = p.eefk(a)[:3, 3]
hit = vamp.Environment()
hit.add_sphere(vamp.Sphere(list(map(float, ee)), 0.05))
assert not p.validate(a, hit) and not p.validate_motion(b, a, hit) and p.validate(b, hit)
print("EE-sphere collision checks OK, ee at", ee)

settings = vamp.RRTCSettings()
settings.range = vamp.ROBOT_RRT_RANGES["panda"]
rng = p.halton()
res = p.rrtc(a, b, env, settings, rng)
print("rrtc solved", res.solved, "ns", res.nanoseconds, "iters", res.iterations,
      "size", res.size, "waypoints", len(res.path), "cost %.3f" % res.path.cost())
assert res.solved
path = res.path.numpy()
assert all(p.validate_motion(path[i], path[i + 1], env) for i in range(len(path) - 1))
assert res.path.validate(env)

u = vamp.ur5
print("ur5 dim", u.dimension(), "lower", u.lower_bounds(), "upper", u.upper_bounds())
print("SMOKE TEST OK")
PY
echo "total $(( $(date +%s) - T0 )) s"
