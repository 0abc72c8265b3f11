# The coexplore services (ARCHITECTURE.md §1). `coexplore up` runs this same file as local
# processes; in containers (README "Deployment"):
#
#   docker compose -f deploy/compose.yaml up --build --exit-code-from sim_bridge
#
# runs one episode and exits with its outcome (0 accepted, 1 violated / infeasible /
# timeout, 3 the run broke); --exit-code-from stops every other container then.
# Variables (${NAME:-default}) are set by `coexplore up` from its options, or by you.
name: coexplore

x-service: &service
  image: coexplore:latest
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  init: true
  stop_grace_period: 10s
  # A service that dies is started again, with Docker's doubling back-off (as
  # `coexplore up --restarts` does); it joins the running episode and resumes its state
  # from the state volume.
  restart: on-failure
  volumes: &volumes
    # Your missions and houses (read-only), and the state services resume from.
    - ${COEXPLORE_MISSIONS_DIR:-../missions}:/app/missions:ro
    - ${COEXPLORE_HOUSES_DIR:-./houses}:/app/houses:ro
    - state:/state
  environment: &environment
    COEXPLORE_ROBOT_ID: ${COEXPLORE_ROBOT_ID:-robot1}
    COEXPLORE_EPISODE_ID: ${COEXPLORE_EPISODE_ID:-}
    COEXPLORE_SEED: ${COEXPLORE_SEED:-0}
    COEXPLORE_CLOCK__MODE: ${COEXPLORE_CLOCK_MODE:-lockstep}
    COEXPLORE_CLOCK__REALTIME_RATE: ${COEXPLORE_REALTIME_RATE:-1.0}
    COEXPLORE_CLOCK__MAX_SIM_TIME_S: ${COEXPLORE_MAX_SIM_TIME_S:-600}
    COEXPLORE_BUS__CONNECT: '["${COEXPLORE_ROUTER:-tcp/router:7447}"]'
    COEXPLORE_VLM__URL: ${COEXPLORE_VLM_URL:-http://vlm_stub:8901/v1}
    COEXPLORE_GRID__STATE_DIR: ${COEXPLORE_STATE_DIR:-/state}
    COEXPLORE_MISSION__STATE_DIR: ${COEXPLORE_STATE_DIR:-/state}
    COEXPLORE_STATE_DIR: ${COEXPLORE_STATE_DIR:-/state}
    # A lockstep service creates this file once it is up: its healthcheck is `test -f`,
    # no Python process.
    COEXPLORE_HEALTH_FILE: /tmp/coexplore-healthy
  # Quick checks while starting, then one every 30 s: nothing costly when idle.
  healthcheck: &healthcheck
    test: ["CMD", "test", "-f", "/tmp/coexplore-healthy"]
    interval: 30s
    timeout: 3s
    retries: 3
    start_period: 120s
    start_interval: 1s

services:
  router:
    <<: *service
    command: ["python", "-m", "services.router", "--listen", "${COEXPLORE_ROUTER_LISTEN:-tcp/0.0.0.0:7447}"]
    # Inside the compose network the router listens on every interface of its container;
    # on the host it is published on loopback only (COEXPLORE_PUBLISH_HOST=0.0.0.0 to
    # serve another machine, preferably with deploy/zenoh/robot_secure.json5).
    ports:
      - "${COEXPLORE_PUBLISH_HOST:-127.0.0.1}:${COEXPLORE_ROUTER_PORT:-7447}:7447"
    healthcheck:
      <<: *healthcheck
      test: ["CMD", "bash", "-c", "</dev/tcp/127.0.0.1/7447"]

  vlm_stub:
    <<: *service
    command: ["python", "-m", "services.vlm_stub", "--host", "${COEXPLORE_VLM_HOST:-0.0.0.0}", "--port", "${COEXPLORE_VLM_PORT:-8901}"]
    healthcheck:
      <<: *healthcheck
      test: ["CMD", "bash", "-c", "</dev/tcp/127.0.0.1/${COEXPLORE_VLM_PORT:-8901}"]

  # The live Foxglove view (open ws://127.0.0.1:8765 in Foxglove). Optional: only with
  # `docker compose --profile foxglove up` or `coexplore up --foxglove`. It only listens.
  viewer:
    <<: *service
    profiles: ["foxglove"]
    command: ["python", "-m", "services.viewer", "--host", "${COEXPLORE_FOXGLOVE_HOST:-0.0.0.0}", "--port", "${COEXPLORE_FOXGLOVE_PORT:-8765}", "--house", "${COEXPLORE_HOUSE:-two_room}", "--mission", "${COEXPLORE_MISSION_FILE:-missions/find_fridge.yaml}", "--placeholders", "${COEXPLORE_PLACEHOLDERS:-}"]
    ports:
      - "${COEXPLORE_PUBLISH_HOST:-127.0.0.1}:${COEXPLORE_FOXGLOVE_PORT:-8765}:${COEXPLORE_FOXGLOVE_PORT:-8765}"
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      <<: *healthcheck
      test: ["CMD", "bash", "-c", "</dev/tcp/127.0.0.1/${COEXPLORE_FOXGLOVE_PORT:-8765}"]

  # The clock master: its exit code is the episode's outcome (--exit-code-from sim_bridge).
  sim_bridge:
    <<: *service
    # Not restarted: the simulated world is not persisted; the episode ends with it.
    restart: "no"
    command: ["python", "-m", "services.sim_bridge", "--house", "${COEXPLORE_HOUSE:-two_room}"]
    depends_on:
      router:
        condition: service_healthy

  mapping:
    <<: *service
    command: ["python", "-m", "services.mapping"]
    depends_on:
      router:
        condition: service_healthy

  perception:
    <<: *service
    command: ["python", "-m", "services.perception", "--mission", "${COEXPLORE_MISSION_FILE:-missions/find_fridge.yaml}", "--placeholders", "${COEXPLORE_PLACEHOLDERS:-}"]
    depends_on:
      router:
        condition: service_healthy
      vlm_stub:
        condition: service_healthy

  mission:
    <<: *service
    command: ["python", "-m", "services.mission", "--mission", "${COEXPLORE_MISSION_FILE:-missions/find_fridge.yaml}", "--placeholders", "${COEXPLORE_PLACEHOLDERS:-}"]
    depends_on:
      router:
        condition: service_healthy

  planner:
    <<: *service
    command: ["python", "-m", "services.planner", "--strategy", "${COEXPLORE_STRATEGY:-frontier_then_target}", "--house", "${COEXPLORE_HOUSE:-two_room}"]
    depends_on:
      router:
        condition: service_healthy

volumes:
  state:
