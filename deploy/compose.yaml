# The coexplore services (ARCHITECTURE.md §1). `docker compose -f deploy/compose.yaml up`
# runs them in containers; `coexplore up` runs this same file as local processes.
# Variables (${NAME:-default}) are set by `coexplore up` from its options, or by you.
name: coexplore

x-service: &service
  image: coexplore:latest
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  init: true
  stop_grace_period: 10s
  environment: &environment
    COEXPLORE_ROBOT_ID: ${COEXPLORE_ROBOT_ID:-robot1}
    COEXPLORE_EPISODE_ID: ${COEXPLORE_EPISODE_ID:-}
    COEXPLORE_SEED: ${COEXPLORE_SEED:-0}
    COEXPLORE_STRATEGY: ${COEXPLORE_STRATEGY:-frontier_then_target}
    COEXPLORE_CLOCK__MODE: ${COEXPLORE_CLOCK_MODE:-lockstep}
    COEXPLORE_CLOCK__REALTIME_RATE: ${COEXPLORE_REALTIME_RATE:-1.0}
    COEXPLORE_CLOCK__MAX_SIM_TIME_S: ${COEXPLORE_MAX_SIM_TIME_S:-600}
    COEXPLORE_BUS__CONNECT: '["${COEXPLORE_ROUTER:-tcp/router:7447}"]'
    COEXPLORE_VLM__URL: ${COEXPLORE_VLM_URL:-http://vlm_stub:8901/v1}
    COEXPLORE_GRID__STATE_DIR: ${COEXPLORE_STATE_DIR:-/tmp/coexplore-state}
    COEXPLORE_MISSION__STATE_DIR: ${COEXPLORE_STATE_DIR:-/tmp/coexplore-state}

services:
  router:
    <<: *service
    command: ["python", "-m", "services.router", "--listen", "${COEXPLORE_ROUTER_LISTEN:-tcp/0.0.0.0:7447}"]
    ports:
      - "7447:7447"
    healthcheck:
      test: ["CMD", "python", "-m", "services.launcher.healthcheck", "router"]
      interval: 2s
      timeout: 5s
      retries: 30
      start_period: 2s

  vlm_stub:
    <<: *service
    command: ["python", "-m", "services.vlm_stub", "--host", "${COEXPLORE_VLM_HOST:-0.0.0.0}", "--port", "${COEXPLORE_VLM_PORT:-8901}"]
    healthcheck:
      test: ["CMD", "python", "-m", "services.launcher.healthcheck", "vlm_stub"]
      interval: 2s
      timeout: 5s
      retries: 30
      start_period: 2s

  # The live Foxglove view (open ws://HOST:8765 in Foxglove). Optional: only with
  # `docker compose --profile foxglove up` or `coexplore up --foxglove`. It only listens.
  viewer:
    <<: *service
    profiles: ["foxglove"]
    command: ["python", "-m", "services.viewer", "--host", "${COEXPLORE_FOXGLOVE_HOST:-0.0.0.0}", "--port", "${COEXPLORE_FOXGLOVE_PORT:-8765}", "--house", "${COEXPLORE_HOUSE:-two_room}", "--mission", "${COEXPLORE_MISSION_FILE:-missions/find_fridge.yaml}", "--placeholders", "${COEXPLORE_PLACEHOLDERS:-}"]
    ports:
      - "8765:8765"
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-m", "services.launcher.healthcheck", "viewer"]
      interval: 2s
      timeout: 5s
      retries: 30
      start_period: 2s

  sim_bridge:
    <<: *service
    command: ["python", "-m", "services.sim_bridge", "--house", "${COEXPLORE_HOUSE:-two_room}"]
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-m", "services.launcher.healthcheck", "sim_bridge"]
      interval: 2s
      timeout: 5s
      retries: 30
      start_period: 2s

  mapping:
    <<: *service
    command: ["python", "-m", "services.mapping"]
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-m", "services.launcher.healthcheck", "mapping"]
      interval: 2s
      timeout: 5s
      retries: 30
      start_period: 2s

  perception:
    <<: *service
    command: ["python", "-m", "services.perception", "--mission", "${COEXPLORE_MISSION_FILE:-missions/find_fridge.yaml}", "--placeholders", "${COEXPLORE_PLACEHOLDERS:-}"]
    depends_on:
      router:
        condition: service_healthy
      vlm_stub:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-m", "services.launcher.healthcheck", "perception"]
      interval: 2s
      timeout: 5s
      retries: 30
      start_period: 2s

  mission:
    <<: *service
    command: ["python", "-m", "services.mission", "--mission", "${COEXPLORE_MISSION_FILE:-missions/find_fridge.yaml}", "--placeholders", "${COEXPLORE_PLACEHOLDERS:-}"]
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-m", "services.launcher.healthcheck", "mission"]
      interval: 2s
      timeout: 5s
      retries: 30
      start_period: 2s

  planner:
    <<: *service
    command: ["python", "-m", "services.planner", "--strategy", "${COEXPLORE_STRATEGY:-frontier_then_target}", "--house", "${COEXPLORE_HOUSE:-two_room}"]
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-m", "services.launcher.healthcheck", "planner"]
      interval: 2s
      timeout: 5s
      retries: 30
      start_period: 2s
