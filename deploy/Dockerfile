# One image for the learner and the workers. Build from the repository root:
#
#   docker build -f deploy/Dockerfile -t taxirl:latest .
#   docker build -f deploy/Dockerfile --build-arg BASE_IMAGE=local/debian:bookworm-slim ...
#
# BASE_IMAGE: debian:bookworm-slim from a registry, or the image deploy/make-base-image.sh
# makes where no registry can be reached. TAXIRL_NATIVE=ON compiles for the build machine's
# CPU (faster, but the image then runs only on CPUs with the same instruction set).
# No "# syntax=" line: BuildKit would try to pull that frontend from a registry.
ARG BASE_IMAGE=debian:bookworm-slim

FROM ${BASE_IMAGE} AS build
ARG TAXIRL_NATIVE=OFF
# The same Debian packages as the README's build (tests' tools excluded), from one list.
COPY deploy/install-deps.sh /src/deploy/install-deps.sh
RUN TAXIRL_DEPS=build bash /src/deploy/install-deps.sh && rm -rf /var/lib/apt/lists/*
# Only the sources: build folders and .git of a work tree stay out of the image.
COPY CMakeLists.txt /src/
COPY proto /src/proto
COPY common /src/common
COPY learner /src/learner
COPY worker /src/worker
COPY deploy /src/deploy
RUN cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DTAXIRL_NATIVE=${TAXIRL_NATIVE} -DTAXIRL_BUILD_TESTS=OFF -DTAXIRL_BUILD_BENCH=OFF \
      -DTAXIRL_BUILD_PYTHON=OFF \
 && cmake --build /build --target taxi taxi-learner taxi-worker \
 && strip /build/deploy/taxi /build/learner/taxi-learner /build/worker/taxi-worker

FROM ${BASE_IMAGE} AS runtime
# The shared libraries the three binaries link (ldd): ZeroMQ, protobuf, spdlog and its fmt,
# cpp-httplib (the dashboard). libstdc++6, libgcc-s1 and libc6 are in the base image.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libzmq5 libprotobuf32 libspdlog1.10 libfmt9 libcpp-httplib0.11 \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/log/apt/* /var/log/dpkg.log
RUN groupadd --system --gid 10001 taxirl \
 && useradd --system --uid 10001 --gid taxirl --home-dir /var/lib/taxirl --create-home \
      --shell /usr/sbin/nologin taxirl \
 && install -d -o taxirl -g taxirl -m 0700 /etc/taxirl/keys
COPY --from=build /build/deploy/taxi /build/learner/taxi-learner /build/worker/taxi-worker \
     /usr/local/bin/
# Fails the build when the binaries need a shared library this stage does not have.
RUN ! ldd /usr/local/bin/taxi /usr/local/bin/taxi-learner /usr/local/bin/taxi-worker \
      | grep 'not found'
USER taxirl:taxirl
# Checkpoints and metrics: a named volume (compose) or a PersistentVolumeClaim (k8s) here.
WORKDIR /var/lib/taxirl
EXPOSE 5555
# The dashboard and /metrics, when TAXIRL_HTTP is set.
EXPOSE 8080
# Asks the learner over its own protocol, with the status key when the keys are there (CURVE
# on, as compose and Kubernetes run it); a worker container turns this off (compose) and
# Kubernetes uses its own probes with the same command.
HEALTHCHECK --interval=5s --timeout=4s --start-period=10s --retries=3 \
  CMD ["sh", "-c", "if [ -f /etc/taxirl/keys/status.key ]; then exec taxi status --connect tcp://127.0.0.1:5555 --curve-key /etc/taxirl/keys/status.key --curve-server-key /etc/taxirl/keys/learner.pub ; else exec taxi status --connect tcp://127.0.0.1:5555 ; fi"]
# Plain TCP on loopback by default: a network bind needs keys (or --insecure), SPEC 6.
CMD ["taxi-learner", "--bind", "tcp://127.0.0.1:5555"]
