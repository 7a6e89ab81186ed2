# The simulator flying the book's scenario with the built-in autopilot, its telemetry on
# a mosquitto broker, and (commented out) PX4 SITL flying it instead.
#
#   cp docker/env.example docker/.env       # then set the two passwords in it
#   docker compose -f docker/compose.yaml up --build
#
# Ports on the host (loopback only): 1883 MQTT. The simulator sends MAVLink to a ground
# station on the host (QGroundControl, MAVProxy: UDP 14550) and to an SDK (MAVSDK: UDP
# 14540) through host.docker.internal. Not run on the project's machines (no Docker
# engine there); tests/process/test_docker_files.py checks that every sitl command here parses.
name: sitl-bridge

services:
  sitl:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: sitl-bridge:local
    # the image's entrypoint is `sitl`: these are its arguments
    command:
      - fly
      - --autopilot
      - builtin
      - --mission
      - missions/book-scenario.plan
      - --air-start
      - --speed
      - "1"
      - --gcs
      - udpout:host.docker.internal:14550
      - --sdk
      - udpout:host.docker.internal:14540
      - --mqtt
      - mqtt://sitl@mosquitto:1883/sitl
      - --bind
      - 0.0.0.0
    environment:
      # the MQTT password of user "sitl" (the URL names the user, not the password)
      SITL_MQTT_PASSWORD: ${SITL_MQTT_PASSWORD:?set SITL_MQTT_PASSWORD in docker/.env}
    extra_hosts:
      - host.docker.internal:host-gateway
    depends_on:
      - mosquitto
    restart: "no"

  mosquitto:
    image: eclipse-mosquitto:2
    ports:
      - 127.0.0.1:1883:1883
    volumes:
      - ./mosquitto/mosquitto.conf:/mosquitto/config/mosquitto.conf:ro
      - ./mosquitto/acl:/mosquitto/config/acl:ro
      - mosquitto-auth:/mosquitto/auth
      - mosquitto-data:/mosquitto/data
    depends_on:
      mosquitto-passwords:
        condition: service_completed_successfully
    restart: unless-stopped

  # writes the hashed password file of users "sitl" and "operator" from docker/.env
  mosquitto-passwords:
    image: eclipse-mosquitto:2
    environment:
      SITL_MQTT_PASSWORD: ${SITL_MQTT_PASSWORD:?set SITL_MQTT_PASSWORD in docker/.env}
      OPERATOR_MQTT_PASSWORD: ${OPERATOR_MQTT_PASSWORD:?set OPERATOR_MQTT_PASSWORD in docker/.env}
    entrypoint: ["/bin/sh", "-c"]
    command:
      - >-
        mosquitto_passwd -c -b /mosquitto/auth/passwd sitl "$$SITL_MQTT_PASSWORD" &&
        mosquitto_passwd -b /mosquitto/auth/passwd operator "$$OPERATOR_MQTT_PASSWORD" &&
        chown mosquitto:mosquitto /mosquitto/auth/passwd && chmod 0600 /mosquitto/auth/passwd
    volumes:
      - mosquitto-auth:/mosquitto/auth
    restart: "no"

  # --- PX4 (uncomment this block, and comment out the `sitl` service above) ----------
  ## PX4 publishes no runtime image: build px4_sitl_default into an image of your own
  ## (PX4-Autopilot's Tools/setup/ubuntu.sh or the px4io/px4-dev images) and name it
  ## here. The simulator is the lockstep TCP server on 4560; PX4 connects to it.
  ## (Lines with one # are the services; tests/process/test_docker_files.py parses them too.)
  # sitl-px4:
  #   image: sitl-bridge:local
  #   command: [fly, --autopilot, px4, --aircraft, c172, --port, "4560", --bind, 0.0.0.0, --speed, "1"]
  #   ports:
  #     - 127.0.0.1:4560:4560
  # px4:
  #   image: px4-sitl:local
  #   environment:
  #     PX4_SYS_AUTOSTART: "1030"
  #     PX4_SIM_HOST_ADDR: sitl-px4
  #   command: [build/px4_sitl_default/bin/px4, -d]
  #   ports:
  #     - 14550:14550/udp
  #     - 14540:14540/udp
  #   depends_on:
  #     - sitl-px4
  # --- end PX4 -------------------------------------------------------------------------

volumes:
  mosquitto-auth:
  mosquitto-data:
