# Multi-stage build of the VICX runtime image: vicx-server, vicx-videogen and the vicx client
# (vicx eval). The build stage installs the full toolchain through deploy/install-deps.sh; the
# final stage has only the runtime libraries, the binaries, the shipped model and prompts, and
# runs as an unprivileged user.
#   docker build -f deploy/container/Dockerfile -t vicx:latest .
#   (or: podman build ...)
FROM debian:bookworm AS build
WORKDIR /src
COPY . .
RUN bash deploy/install-deps.sh --no-trainer \
 && cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DVICX_BUILD_TESTS=OFF \
          -DVICX_WITH_TRAINER=OFF \
 && cmake --build /build --target vicx vicx-server vicx-videogen \
 && mkdir -p /out/bin /out/lib \
 && cp /build/bin/vicx /build/bin/vicx-server /build/bin/vicx-videogen /out/bin/

FROM debian:bookworm-slim AS runtime
# Runtime libraries only: what `ldd` lists for the three binaries (FAISS links statically),
# plus the GL libraries the renderer opens at run time (OSMesa, EGL).
RUN apt-get update && apt-get install -y --no-install-recommends \
      libgrpc++1.51 libgrpc29 libprotobuf32 libabsl20220623 libspdlog1.10 libfmt9 \
      libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 libopencv-videoio406 \
      libmujoco2.2.2 libosmesa6 libegl1 libegl-mesa0 libgl1 \
      libopenblas0-pthread libgomp1 libprometheus-cpp-core1.0 libpng16-16 zlib1g \
      ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /var/lib/vicx --create-home vicx
COPY --from=build /out/bin/ /usr/local/bin/
COPY models/ /opt/vicx/models/
USER 10001:10001
WORKDIR /var/lib/vicx
# gRPC and Prometheus ports of vicx-server; vicx-videogen listens on 50061.
EXPOSE 50051 9464 50061
ENTRYPOINT ["/usr/local/bin/vicx-server"]
CMD ["--model", "/opt/vicx/models/v2t-icon-cpu", "--store", "/data/store", \
     "--segmenter", "/opt/vicx/models/arm-segmenter", \
     "--listen", "0.0.0.0:50051", "--metrics-listen", "0.0.0.0:9464"]
