# Shared set-up steps of scripts/test.sh and scripts/test-rerun.sh (sourced, not run).
# Each step installs what is missing, or says in one line what to install and exits 1.
# Root installs Debian packages with apt-get; a normal user through `sudo -n` where it is
# allowed without a password. The Python tools live in a virtual environment in target/,
# never in the system Python.

VENV=${CLIMB_VENV:-target/py-venv}
PY=$VENV/bin/python

say() { echo "$(basename "$0"): $*" >&2; }

# need_debs PKG...: the Debian packages named are installed, or installs them.
need_debs() {
  command -v dpkg >/dev/null 2>&1 || return 0 # not Debian: the tests say what they miss
  local missing=() pkg
  for pkg in "$@"; do
    dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
  done
  [ "${#missing[@]}" -eq 0 ] && return 0
  local sudo=()
  if [ "$(id -u)" != 0 ]; then
    if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
      sudo=(sudo -n)
    else
      say "missing Debian packages: ${missing[*]} (install them: sudo apt-get install -y ${missing[*]})"
      exit 1
    fi
  fi
  say "installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  "${sudo[@]}" apt-get update -qq
  "${sudo[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
}

# need_venv: the virtual environment $VENV exists and runs, or is made with python3 -m venv.
need_venv() {
  "$PY" -c '' 2>/dev/null && return 0
  command -v python3 >/dev/null 2>&1 || { say "python3 is not on the PATH (install Python 3.9 or newer)"; exit 1; }
  rm -rf "$VENV"
  if ! python3 -m venv "$VENV" >/dev/null 2>&1; then
    # Debian's Python ships venv's pip bootstrap apart, as python3-venv.
    rm -rf "$VENV"
    need_debs python3-venv
    python3 -m venv "$VENV" || { say "python3 -m venv failed (install your Python's venv module)"; exit 1; }
  fi
}

# need_requirements FILE: the venv holds FILE's packages; pip runs only when FILE changed
# since the last install into this venv (a stamp with its hash).
need_requirements() {
  local file=$1 stamp
  stamp="$VENV/.$(basename "$file").sha256"
  if [ -f "$stamp" ] && sha256sum --status -c "$stamp" 2>/dev/null; then
    return 0
  fi
  say "installing $(tr '\n' ' ' <"$file")into $VENV"
  "$PY" -m pip install -q --disable-pip-version-check -r "$file" \
    || { say "pip could not install $file's packages into $VENV"; exit 1; }
  sha256sum "$file" >"$stamp"
}

# wheel_digest WHEEL: a hash of the wheel's files, without what differs between builds of the
# same code (zip dates, the SBOM's serial number and time, and RECORD, which hashes the SBOM).
wheel_digest() {
  "$PY" - "$1" <<'PYEOF'
import hashlib, sys, zipfile
z = zipfile.ZipFile(sys.argv[1])
h = hashlib.sha256()
for name in sorted(z.namelist()):
    if "/sboms/" in name or name.endswith(".dist-info/RECORD"):
        continue
    h.update(name.encode() + b"\0" + z.read(name))
print(h.hexdigest())
PYEOF
}
