"""MQTT telemetry and commands (aiomqtt in its own thread, fed through queues).

Owns the broker URL and TLS settings, the JSON payloads, the commands a broker
client may send, the link and its ``Service`` for the ``sitl fly`` runner. May
import ``bridge.run.service``, ``sitl.cursor`` and ``sitl``.
"""
