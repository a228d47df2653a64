name: "bom"
rates: {imu: 200}
rates: {imu: 100}
