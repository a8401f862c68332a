# Two pmstream-server replicas behind nginx (docker/nginx.conf), models on a shared volume.
#   docker compose -f docker/compose.yaml up --build
# then stream ws://localhost:8080/v1/stream/{id} or GET http://localhost:8080/v1/models.
# Put .pm (or mesh) files into the "models" volume, e.g.
#   docker compose -f docker/compose.yaml cp bunny.pm pmstream-1:/models/   (or bind-mount a folder)
name: pmstream

x-server: &server
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: pmstream-server
  # Behind nginx the kernel's delivery rate is the hop to nginx, not the client's link: frames
  # grow by doubling only, so a slow client still gets the first refinements in small frames.
  # The models' bytes are held in unlinked files on the container's disk (sendfile from the
  # page cache); /models is read-only and /cache is tmpfs, where they would be memfds.
  command: ["--frame-time", "0", "--spool", "/var/tmp"]
  restart: unless-stopped
  stop_grace_period: 10s
  volumes:
    - models:/models:ro
  # Each replica builds mesh files into a cache of its own (no two writers on one file).
  tmpfs:
    - /cache
  expose:
    - "8080"

services:
  pmstream-1:
    <<: *server
  pmstream-2:
    <<: *server
  nginx:
    image: nginx:1.22
    depends_on: [pmstream-1, pmstream-2]
    ports:
      - "8080:80"
    volumes:
      - ./nginx.conf:/etc/nginx/conf.d/default.conf:ro
    restart: unless-stopped

volumes:
  models:
