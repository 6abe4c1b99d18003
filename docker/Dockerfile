# Build and run the anseroids suite on a testbed computer.
#   docker build -t anseroids -f docker/Dockerfile .
#   docker run --rm -it --net=host --device /dev/bus/usb -v "$PWD/config:/config" -v "$PWD/runs:/runs" \
#     anseroids launch /config/fleet_testbed5.yaml --duration 60 --out /runs/flight1
FROM rust:1.88-bookworm AS build
WORKDIR /src
COPY . .
# crazyflie-lib compiles libusb from vendored sources; pkg-config and udev headers help it.
RUN apt-get update && apt-get install -y --no-install-recommends pkg-config libudev-dev \
    && rm -rf /var/lib/apt/lists/*
# The radio backend (crazyflie-lib, tokio) goes into the bridge's own binary only; `anseroids
# launch` runs it for `backend: crazyflie`, and every other node (controllers, wake, recorder)
# from `anseroids`, which links neither.
RUN cargo build --release --bin anseroids \
    && cargo build --release -p fleet_bridge --features crazyflie --bin fleet_bridge

FROM debian:bookworm-slim
RUN apt-get update && apt-get install -y --no-install-recommends ca-certificates libudev1 \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/target/release/anseroids /src/target/release/fleet_bridge /usr/local/bin/
COPY config /config
# Crazyradio PA (1915:7777) and Crazyflie USB (0483:5740) need access to the device nodes;
# running as root inside the container with --device passes them through.
ENTRYPOINT ["anseroids"]
CMD ["launch", "/config/fleet_testbed5.yaml", "--duration", "60", "--out", "/runs/flight"]
