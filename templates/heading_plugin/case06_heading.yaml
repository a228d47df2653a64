# Case 6 (IMU + DVL + pressure, configs/case06.yaml) plus the template's heading update.
#   cmake -S templates/heading_plugin -B templates/heading_plugin/build -DCMAKE_PREFIX_PATH=<dvio prefix>
#   cmake --build templates/heading_plugin/build
#   dvio run templates/heading_plugin/case06_heading.yaml --data DATASET_WITH_HEADING_CSV
include: ../../configs/case06.yaml
plugin_path: [build]   # relative to this file: where dvio_add_plugin put dvio_heading.so
plugins:
  heading: { sigma: 0.01 }   # rad; `dvio plugins --describe heading` lists the other keys
