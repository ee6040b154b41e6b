#!/usr/bin/env python3
"""Talks to the real aibod with Python's grpcio (an independent gRPC
implementation): the standard health check, server reflection (over TCP and
the Unix socket) and aibo.v1 calls, so the protocol is not only tested
against our own C++ stubs.

Exits non-zero (with the reason) when the server misbehaves."""

import argparse
import importlib.util
import os
import signal
import subprocess
import sys
import tempfile
import time

import grpc


def load(path):
    spec = importlib.util.spec_from_file_location(os.path.basename(path)[:-3], path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--aibod", required=True)
    ap.add_argument("--protoc", required=True)
    ap.add_argument("--proto-dir", required=True, help="the aibo .proto sources")
    ap.add_argument("--std-proto-dir", required=True, help="health/reflection messages")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory(prefix="aibod-py-") as tmp:
        gen = os.path.join(tmp, "gen")
        os.mkdir(gen)
        subprocess.run([args.protoc, "-I", args.proto_dir, "--python_out", gen,
                        "aibo/v1/common.proto", "aibo/v1/control.proto"], check=True)
        subprocess.run([args.protoc, "-I", args.std_proto_dir, "--python_out", gen,
                        "grpc/health/v1/health.proto",
                        "grpc/reflection/v1alpha/reflection.proto"], check=True)
        sys.path.insert(0, gen)
        from aibo.v1 import control_pb2
        from google.protobuf import descriptor_pb2
        # Their package is "grpc", which grpcio owns: load them by path.
        health_pb2 = load(os.path.join(gen, "grpc/health/v1/health_pb2.py"))
        reflection_pb2 = load(os.path.join(gen, "grpc/reflection/v1alpha/reflection_pb2.py"))

        port_file = os.path.join(tmp, "port")
        socket_path = os.path.join(tmp, "aibod.sock")
        proc = subprocess.Popen([args.aibod, "--listen", "127.0.0.1:0", "--port-file", port_file,
                                 "--local-socket", "unix:" + socket_path,
                                 "--metrics-listen", "off", "--state-dir",
                                 os.path.join(tmp, "state"), "--log-level", "warn"])
        try:
            deadline = time.time() + 20
            while not os.path.exists(port_file):
                if proc.poll() is not None or time.time() > deadline:
                    raise SystemExit("aibod did not start")
                time.sleep(0.02)
            with open(port_file) as f:
                port = int(f.read())
            channel = grpc.insecure_channel("127.0.0.1:%d" % port)

            check = channel.unary_unary(
                "/grpc.health.v1.Health/Check",
                request_serializer=health_pb2.HealthCheckRequest.SerializeToString,
                response_deserializer=health_pb2.HealthCheckResponse.FromString)
            # A slow start answers NOT_SERVING (or UNAVAILABLE) until recovered.
            while True:
                try:
                    reply = check(health_pb2.HealthCheckRequest(service=""), timeout=10)
                except grpc.RpcError as e:
                    if e.code() != grpc.StatusCode.UNAVAILABLE or time.time() > deadline:
                        raise
                    reply = None
                if reply is not None and (
                        reply.status == health_pb2.HealthCheckResponse.SERVING
                        or time.time() > deadline):
                    break
                time.sleep(0.02)
            if reply.status != health_pb2.HealthCheckResponse.SERVING:
                raise SystemExit("health: expected SERVING, got %s" % reply.status)

            # Reflection answers on both listeners, TCP and the Unix socket.
            local = grpc.insecure_channel("unix:" + socket_path)
            for where, ch in (("tcp", channel), ("the socket", local)):
                info = ch.stream_stream(
                    "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
                    request_serializer=reflection_pb2.ServerReflectionRequest.SerializeToString,
                    response_deserializer=reflection_pb2.ServerReflectionResponse.FromString)
                requests = [reflection_pb2.ServerReflectionRequest(list_services=""),
                            reflection_pb2.ServerReflectionRequest(
                                file_containing_symbol="aibo.v1.Control")]
                responses = list(info(iter(requests), timeout=10))
                services = {s.name for s in responses[0].list_services_response.service}
                for want in ("aibo.v1.RobotLink", "aibo.v1.Teleop", "aibo.v1.Control",
                             "aibo.v1.Policy", "aibo.v1.Events", "grpc.health.v1.Health"):
                    if want not in services:
                        raise SystemExit("reflection over %s: %s missing from %s"
                                     % (where, want, sorted(services)))
                methods = set()
                for blob in responses[1].file_descriptor_response.file_descriptor_proto:
                    fd = descriptor_pb2.FileDescriptorProto.FromString(blob)
                    for svc in fd.service:
                        if svc.name == "Control":
                            methods |= {m.name for m in svc.method}
                if not {"SetMode", "GetStatus", "SetParams"} <= methods:
                    raise SystemExit("reflection over %s: Control methods %s"
                                     % (where, sorted(methods)))

            control = "/aibo.v1.Control/"
            set_mode = channel.unary_unary(
                control + "SetMode",
                request_serializer=control_pb2.SetModeRequest.SerializeToString,
                response_deserializer=control_pb2.ModeReply.FromString)
            get_status = channel.unary_unary(
                control + "GetStatus",
                request_serializer=control_pb2.GetStatusRequest.SerializeToString,
                response_deserializer=control_pb2.StatusReply.FromString)
            mode = set_mode(control_pb2.SetModeRequest(mode="teach"), timeout=10)
            if (mode.mode, mode.previous) != ("teach", "idle"):
                raise SystemExit("SetMode: got %s" % mode)
            status = get_status(control_pb2.GetStatusRequest(), timeout=10)
            if status.mode != "teach" or status.robot_linked:
                raise SystemExit("GetStatus: got %s" % status)
            try:
                set_mode(control_pb2.SetModeRequest(mode="sleepy"), timeout=10)
                raise SystemExit("SetMode('sleepy') was accepted")
            except grpc.RpcError as e:
                if e.code() != grpc.StatusCode.INVALID_ARGUMENT or "mode" not in e.details():
                    raise SystemExit("SetMode('sleepy'): %s %s" % (e.code(), e.details()))
            # The socket sees the same daemon.
            local_status = local.unary_unary(
                control + "GetStatus",
                request_serializer=control_pb2.GetStatusRequest.SerializeToString,
                response_deserializer=control_pb2.StatusReply.FromString)(
                    control_pb2.GetStatusRequest(), timeout=10)
            if local_status.mode != "teach":
                raise SystemExit("GetStatus over the socket: got %s" % local_status)
            local.close()
            channel.close()
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
            code = proc.wait(timeout=10)
        if code != 0:
            raise SystemExit("aibod exited %d after SIGTERM" % code)
    print("python grpcio interop: ok")


if __name__ == "__main__":
    main()
