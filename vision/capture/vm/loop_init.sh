# Sourced by the kernel-tier VM's /init after the probe runs (build_initramfs.sh --init-extra):
# the marker frame through vivid's HDMI output -> capture loop (vivid_loop.cc), then the looped Y
# plane, gzipped and base64-encoded, on the console for the host to detect the markers in.
echo "===MESHSTEER-LOOP-BEGIN==="
timeout 30 /bin/vivid_loop --capture /dev/video0 --frame /marker.yuyv --size 640x480 --frames 10 \
  --out /tmp/looped.y 2>&1
echo "loop_exit=$?"
echo "===MESHSTEER-LOOP-END==="
if [ -f /tmp/looped.y ]; then
  echo "===MESHSTEER-LOOP-FRAME-BEGIN==="
  gzip -c /tmp/looped.y | base64
  echo "===MESHSTEER-LOOP-FRAME-END==="
fi
