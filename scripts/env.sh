# Source me: the environment of this workspace (venv + ROS prefix + colcon install).
# `source scripts/env.sh --no-install` leaves out install/ (used during the build).
_pneu_repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# PNEU_DDS_TRANSPORT (below) is checked first: a bad value sets nothing.
case "${PNEU_DDS_TRANSPORT:-shm}" in
    udp|shm) ;;
    *) echo "scripts/env.sh: PNEU_DDS_TRANSPORT = '$PNEU_DDS_TRANSPORT' must be one of udp, shm" \
            "(nothing of this workspace's environment was set)" >&2
       unset _pneu_repo
       return 2 2>/dev/null || exit 2 ;;
esac
export VIRTUAL_ENV="$_pneu_repo/.venv"
case ":$PATH:" in *":$VIRTUAL_ENV/bin:"*) ;; *) export PATH="$VIRTUAL_ENV/bin:$PATH" ;; esac
# The wheels lay the venv out as a ROS prefix but do not export it.
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# PNEU_DDS_TRANSPORT=udp: DDS over UDPv4 only, no Fast DDS shared memory (README, "DDS
# transport"; default shm, Fast DDS as it is).  The same rule as pneu_twin/dds/__init__.py
# (transport_env, which the launcher applies to every node it starts), for this shell's
# own ROS processes; a profile file of your own is left alone.
_pneu_profile="$_pneu_repo/pneu_twin/pneu_twin/dds/udp_localhost.xml"
case "${FASTRTPS_DEFAULT_PROFILES_FILE:-}:${FASTDDS_DEFAULT_PROFILES_FILE:-}" in
    ":" | "$_pneu_profile:" | ":$_pneu_profile" | "$_pneu_profile:$_pneu_profile") _pneu_own=1 ;;
    *) _pneu_own=0 ;;
esac
if [ "${PNEU_DDS_TRANSPORT:-shm}" = udp ] && [ "$_pneu_own" = 1 ] &&
   [ "${RMW_IMPLEMENTATION#rmw_fastrtps}" != "$RMW_IMPLEMENTATION" ]; then
    case "${ROS_AUTOMATIC_DISCOVERY_RANGE:-SUBNET}" in
        LOCALHOST|localhost)
            export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
            export FASTRTPS_DEFAULT_PROFILES_FILE="$_pneu_profile" ;;
        SUBNET|subnet)
            export FASTDDS_BUILTIN_TRANSPORTS="${FASTDDS_BUILTIN_TRANSPORTS:-UDPv4}" ;;
    esac
fi
if [ "${1:-}" != "--no-install" ] && [ -f "$_pneu_repo/install/setup.bash" ]; then
    # colcon's scripts are not written for `set -u`
    _pneu_u="$(set +o | grep nounset)"; set +u
    # shellcheck disable=SC1091
    COLCON_TRACE= source "$_pneu_repo/install/setup.bash"
    eval "$_pneu_u"
fi
unset _pneu_repo _pneu_u _pneu_profile _pneu_own
