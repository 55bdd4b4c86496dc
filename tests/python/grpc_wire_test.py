#!/usr/bin/env python3
"""A gRPC implementation we did not write calls vicx-server using only our .proto files.

The client side is Debian's python3-grpcio with python3-protobuf: the message modules are
generated at test time by protoc from proto/ (and from the standard reflection protocol in
tests/python/protos/), and every RPC goes through grpcio's generic unary_unary / stream_stream
calls, so nothing of our C++ code or of generated service stubs is involved. Against a server
on a tiny bundle (make_tiny_bundle) it checks the standard health and reflection services,
GetInfo, TranslateVideo with raw RGB frames, that TranslateStream returns the same states in
contiguous pieces, RetrieveRefs, the INVALID_ARGUMENT messages the protocol documents, and that
SIGHUP reloads it in place and SIGTERM drains it to exit code 0.

usage: grpc_wire_test.py VICX_SERVER MAKE_TINY_BUNDLE PROTOC PROTO_DIR SCRATCH_DIR
"""
import importlib.util
import math
import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
import time

import grpc
import numpy as np
from google.protobuf import descriptor_pb2

HERE = os.path.dirname(os.path.abspath(__file__))
TEST_PROTO_DIR = os.path.join(HERE, "protos")
RPC_TIMEOUT_S = 60
NUM_FRAMES = 40
LONG_FRAMES = 60
STREAM_CHUNK = 7  # frames per TranslateStream message
SIZE = 64
RED = (160, 20, 20)


def fail(msg):
    print(f"FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def generate_modules(protoc, proto_dir, out):
    """protoc --python_out for our protos and the reflection protocol; returns the modules."""
    ours = ["vicx/v1/frames.proto", "vicx/v1/translator.proto", "vicx/v1/planner.proto",
            "grpc/health/v1/health.proto"]
    subprocess.run([protoc, f"--python_out={out}", f"-I{proto_dir}", f"-I{TEST_PROTO_DIR}"]
                   + ours + ["grpc/reflection/v1alpha/reflection.proto"], check=True)
    sys.path.insert(0, out)
    from vicx.v1 import frames_pb2, planner_pb2, translator_pb2  # noqa: F401 (planner: compiles)

    # The grpc.* modules would collide with the installed `grpc` package, so load them by
    # path; they import nothing but google.protobuf.
    def load(name, rel):
        spec = importlib.util.spec_from_file_location(name, os.path.join(out, rel))
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod

    health_pb2 = load("wire_health_pb2", "grpc/health/v1/health_pb2.py")
    reflection_pb2 = load("wire_reflection_pb2", "grpc/reflection/v1alpha/reflection_pb2.py")
    return frames_pb2, translator_pb2, health_pb2, reflection_pb2


def log_tail(path, lines=30):
    try:
        with open(path, errors="replace") as f:
            return "".join(f.readlines()[-lines:])
    except OSError as e:
        return f"(no log: {e})"


def start_server(server, bundle, log_path):
    log = open(log_path, "wb")
    proc = subprocess.Popen(
        [server, "--model", os.path.join(bundle, "model"), "--store",
         os.path.join(bundle, "store"), "--listen", "127.0.0.1:0", "--metrics-listen", ""],
        stdout=subprocess.PIPE, stderr=log, stdin=subprocess.DEVNULL)
    log.close()
    return proc


def wait_for_port(proc, log_path, timeout_s=60):
    lines = queue.Queue()

    def reader():
        for line in proc.stdout:
            lines.put(line.decode("utf-8", "replace"))
        lines.put(None)

    threading.Thread(target=reader, daemon=True).start()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=0.5)
        except queue.Empty:
            continue
        if line is None:
            proc.wait(5)
            fail(f"vicx-server exited ({proc.returncode}) before serving; log tail:\n"
                 + log_tail(log_path))
        # Only this line is the contract; other stdout lines (log output) are skipped. The
        # reader thread keeps draining stdout so the server never blocks on a full pipe.
        m = re.fullmatch(r"vicx-server: serving on port (\d+) \(metrics port (\d+)\)\n?", line)
        if m:
            return int(m.group(1))
    fail(f"vicx-server did not print its port within {timeout_s} s; log tail:\n"
         + log_tail(log_path))


def make_frames(n):
    """Black frames with a thick red diagonal stroke whose end moves with the frame index."""
    frames = []
    for i in range(n):
        img = np.zeros((SIZE, SIZE, 3), dtype=np.uint8)
        for s in range(16 + i * 39 // (n - 1)):  # from (row 56, col 8) up and to the right
            r, c = 56 - s, 8 + s
            img[r - 1:r + 2, c - 1:c + 2] = RED
        frames.append(img)
    return frames


def raw_frame(frames_pb2, img):
    h, w, _ = img.shape
    return frames_pb2.Frame(encoding=frames_pb2.IMAGE_ENCODING_RAW_RGB8, width=w, height=h,
                            data=np.ascontiguousarray(img).tobytes())


def state_tuple(s):
    return (s.x, s.y, s.z, s.gripper)


def check_health(channel, health_pb2):
    check = channel.unary_unary(
        "/grpc.health.v1.Health/Check",
        request_serializer=health_pb2.HealthCheckRequest.SerializeToString,
        response_deserializer=health_pb2.HealthCheckResponse.FromString)
    for service in ("", "vicx.v1.Translator"):
        resp = check(health_pb2.HealthCheckRequest(service=service), timeout=RPC_TIMEOUT_S)
        assert resp.status == health_pb2.HealthCheckResponse.SERVING, \
            f"health of {service!r}: {health_pb2.HealthCheckResponse.ServingStatus.Name(resp.status)}"


def check_reflection(channel, reflection_pb2):
    info = channel.stream_stream(
        "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
        request_serializer=reflection_pb2.ServerReflectionRequest.SerializeToString,
        response_deserializer=reflection_pb2.ServerReflectionResponse.FromString)
    requests = [reflection_pb2.ServerReflectionRequest(list_services="*"),
                reflection_pb2.ServerReflectionRequest(file_containing_symbol="vicx.v1.Translator")]
    responses = list(info(iter(requests), timeout=RPC_TIMEOUT_S))
    assert len(responses) == 2, f"{len(responses)} reflection responses for 2 requests"
    listed, found = responses

    assert listed.WhichOneof("message_response") == "list_services_response", listed
    names = {s.name for s in listed.list_services_response.service}
    for want in ("vicx.v1.Translator", "grpc.health.v1.Health"):
        assert want in names, f"reflection list_services lacks {want}: {sorted(names)}"

    assert found.WhichOneof("message_response") == "file_descriptor_response", found
    blobs = found.file_descriptor_response.file_descriptor_proto
    assert len(blobs) >= 1, "file_containing_symbol vicx.v1.Translator returned no files"
    files = []
    for blob in blobs:
        fd = descriptor_pb2.FileDescriptorProto()
        fd.ParseFromString(blob)
        files.append(fd)
    assert files[0].package == "vicx.v1", f"{files[0].name}: package {files[0].package!r}"
    services = {s.name for fd in files if fd.package == "vicx.v1" for s in fd.service}
    assert "Translator" in services, f"no Translator service in {[f.name for f in files]}"
    return sorted(names), [fd.name for fd in files]


def check_video(translate, pb, frames, options, info):
    video = translate(pb.TranslateVideoRequest(frames=frames, options=options),
                      timeout=RPC_TIMEOUT_S)
    n = len(frames)
    assert len(video.states) == n, f"TranslateVideo: {len(video.states)} states for {n} frames"
    for i, s in enumerate(video.states):
        assert all(math.isfinite(v) for v in state_tuple(s)), f"states[{i}] = {s}"
    assert video.model_id, "TranslateVideo: empty model_id"
    assert video.model_id == info.model.model_id, \
        f"TranslateVideo model_id {video.model_id!r}, GetInfo's {info.model.model_id!r}"
    assert video.num_refs == 5, f"TranslateVideo num_refs {video.num_refs}"
    assert video.timings.total_ms > 0, f"timings.total_ms {video.timings.total_ms}"
    return video


def check_stream(stream, pb, frames, options, video):
    """Streams `frames` in STREAM_CHUNK-frame messages; the states must equal `video`'s."""
    n = len(frames)
    requests = [pb.TranslateStreamRequest(frames=frames[b:b + STREAM_CHUNK])
                for b in range(0, n, STREAM_CHUNK)]
    requests[0].options.CopyFrom(options)  # the options go in the first message only
    pieces = list(stream(iter(requests), timeout=RPC_TIMEOUT_S))
    streamed = []
    for k, piece in enumerate(pieces):
        assert piece.first_frame == len(streamed), \
            f"stream of {n}: response {k} first_frame {piece.first_frame}, want {len(streamed)}"
        streamed.extend(piece.states)
    assert len(streamed) == n, f"stream of {n}: {len(streamed)} states"
    a = np.array([state_tuple(s) for s in streamed])
    b = np.array([state_tuple(s) for s in video.states])
    diff = np.abs(a - b)
    worst = float(diff.max())
    assert worst <= 1e-5, (f"stream of {n}: states differ from TranslateVideo's by {worst} "
                           f"(frame {int(np.argmax(diff.max(axis=1)))})")
    return pieces, worst


def main():
    server, make_bundle, protoc, proto_dir, scratch = sys.argv[1:6]
    work = os.path.join(scratch, "grpc-wire")
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    bundle = os.path.join(work, "bundle")
    subprocess.run([make_bundle, bundle], check=True, stdout=subprocess.DEVNULL)
    gen = os.path.join(work, "gen")
    os.makedirs(gen)
    frames_pb2, pb, health_pb2, reflection_pb2 = generate_modules(protoc, proto_dir, gen)

    log_path = os.path.join(work, "vicx-server.log")
    proc = start_server(server, bundle, log_path)
    try:
        port = wait_for_port(proc, log_path)
        channel = grpc.insecure_channel(f"127.0.0.1:{port}")
        grpc.channel_ready_future(channel).result(timeout=RPC_TIMEOUT_S)

        def unary(name, req, resp):
            return channel.unary_unary(f"/vicx.v1.Translator/{name}",
                                       request_serializer=req.SerializeToString,
                                       response_deserializer=resp.FromString)

        translate = unary("TranslateVideo", pb.TranslateVideoRequest, pb.TranslateVideoResponse)
        stream = channel.stream_stream(
            "/vicx.v1.Translator/TranslateStream",
            request_serializer=pb.TranslateStreamRequest.SerializeToString,
            response_deserializer=pb.TranslateStreamResponse.FromString)
        retrieve = unary("RetrieveRefs", pb.RetrieveRefsRequest, pb.RetrieveRefsResponse)
        get_info = unary("GetInfo", pb.GetInfoRequest, pb.GetInfoResponse)

        check_health(channel, health_pb2)
        services, refl_files = check_reflection(channel, reflection_pb2)

        info = get_info(pb.GetInfoRequest(), timeout=RPC_TIMEOUT_S)
        assert info.model.max_refs == 5, f"model.max_refs {info.model.max_refs}"
        assert info.model.window == 25, f"model.window {info.model.window}"
        assert info.store.entries == 180, f"store.entries {info.store.entries}"
        assert len(info.store.shard_entries) == 2, f"shard_entries {list(info.store.shard_entries)}"

        images = make_frames(NUM_FRAMES)
        frames = [raw_frame(frames_pb2, img) for img in images]
        options = pb.TranslateOptions(num_refs=5)

        video = check_video(translate, pb, frames, options, info)
        pieces, worst = check_stream(stream, pb, frames, options, video)
        # With window 25 and overlap 5 a 40-frame video cannot stream early: the last window of
        # a video is aligned to its end, so until the half-close only frames before the start
        # of the latest window run are final, and the second window (at 20) needs 46 frames.
        # A longer video must come back in more than one message.
        long_frames = [raw_frame(frames_pb2, img) for img in make_frames(LONG_FRAMES)]
        long_video = check_video(translate, pb, long_frames, options, info)
        long_pieces, long_worst = check_stream(stream, pb, long_frames, options, long_video)
        assert len(long_pieces) > 1, \
            f"TranslateStream of {LONG_FRAMES} frames: {len(long_pieces)} response message(s)"

        refs = retrieve(pb.RetrieveRefsRequest(frames=[frames[3], frames[30]], k=3),
                        timeout=RPC_TIMEOUT_S)
        assert len(refs.results) == 2, f"RetrieveRefs: {len(refs.results)} results for 2 frames"
        for q, result in enumerate(refs.results):
            assert len(result.refs) == 3, f"RetrieveRefs results[{q}]: {len(result.refs)} refs"
            scores = [r.score for r in result.refs]
            assert all(x >= y for x, y in zip(scores, scores[1:])), f"scores {scores}"
            for r in result.refs:
                assert r.episode.startswith("ep"), f"episode id {r.episode!r}"

        def expect_invalid(req, needle):
            try:
                translate(req, timeout=RPC_TIMEOUT_S)
            except grpc.RpcError as e:
                assert e.code() == grpc.StatusCode.INVALID_ARGUMENT, \
                    f"want INVALID_ARGUMENT containing {needle!r}, got {e.code()}: {e.details()}"
                assert needle in (e.details() or ""), \
                    f"INVALID_ARGUMENT details {e.details()!r} lack {needle!r}"
                return e.details()
            fail(f"request accepted, want INVALID_ARGUMENT containing {needle!r}")

        errors = [expect_invalid(pb.TranslateVideoRequest(), "frames")]
        bad = pb.TranslateVideoRequest(frames=frames[:3])
        bad.frames[2].data = bad.frames[2].data[:-1]
        errors.append(expect_invalid(bad, "frames[2]"))
        errors.append(expect_invalid(pb.TranslateVideoRequest(
            frames=frames[:3], options=pb.TranslateOptions(num_refs=9)), "num_refs"))

        # SIGHUP reloads model and store in place: a second "serving model" log line, and the
        # same answers afterwards.
        proc.send_signal(signal.SIGHUP)
        deadline = time.time() + 30
        while log_tail(log_path, lines=1 << 20).count("serving model") < 2:
            if time.time() > deadline or proc.poll() is not None:
                fail("no reload after SIGHUP; log tail:\n" + log_tail(log_path))
            time.sleep(0.05)
        again = check_video(translate, pb, frames, options, info)
        assert list(again.states) == list(video.states), "states changed across a SIGHUP reload"

        proc.send_signal(signal.SIGTERM)
        try:
            rc = proc.wait(20)
        except subprocess.TimeoutExpired:
            fail("vicx-server did not exit within 20 s of SIGTERM; log tail:\n"
                 + log_tail(log_path))
        assert rc == 0, f"vicx-server exited {rc} after SIGTERM; log tail:\n{log_tail(log_path)}"
        channel.close()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()

    print(f"ok: reflection lists {services}, Translator in {refl_files}")
    print(f"ok: GetInfo model {info.model.model_id} window {info.model.window}, "
          f"store {info.store.entries} entries in {len(info.store.shard_entries)} shards")
    print(f"ok: TranslateVideo {NUM_FRAMES} states in {video.timings.total_ms:.1f} ms; "
          f"TranslateStream in {len(pieces)} message(s), max diff {worst:.2g}")
    print(f"ok: {LONG_FRAMES} frames: TranslateStream in {len(long_pieces)} messages "
          f"(first_frame {[p.first_frame for p in long_pieces]}), max diff {long_worst:.2g}")
    for d in errors:
        print(f"ok: INVALID_ARGUMENT {d!r}")


if __name__ == "__main__":
    main()
