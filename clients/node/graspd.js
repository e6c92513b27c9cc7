// Node.js client of graspd.v1.DetectionService, over gRPC (@grpc/grpc-js with the .proto files
// loaded by @grpc/proto-loader from ../../proto) and over HTTP/JSON (protobuf's JSON mapping).
'use strict';

const path = require('path');
const grpc = require('@grpc/grpc-js');
const protoLoader = require('@grpc/proto-loader');

const PROTO_ROOT = path.resolve(__dirname, '..', '..', 'proto');
const MAX_MESSAGE_BYTES = 100 * 1024 * 1024;

function loadPackage() {
  const def = protoLoader.loadSync('graspd/v1/detection.proto', {
    includeDirs: [PROTO_ROOT],
    keepCase: false, // lowerCamelCase, the same names as the JSON mapping
    longs: String,
    enums: String,
    defaults: false,
    oneofs: true,
  });
  return grpc.loadPackageDefinition(def).graspd.v1;
}

// Pack an array of [x, y, z] into a graspd.v1.PointCloud (little-endian float32 records).
function packPoints(points, frameId = '') {
  const buf = Buffer.alloc(points.length * 12);
  points.forEach((p, i) => {
    buf.writeFloatLE(p[0], i * 12);
    buf.writeFloatLE(p[1], i * 12 + 4);
    buf.writeFloatLE(p[2], i * 12 + 8);
  });
  return {
    frameId,
    pointCount: points.length,
    pointStrideBytes: 12,
    fields: [
      { name: 'x', offsetBytes: 0, dataType: 'DATA_TYPE_FLOAT32' },
      { name: 'y', offsetBytes: 4, dataType: 'DATA_TYPE_FLOAT32' },
      { name: 'z', offsetBytes: 8, dataType: 'DATA_TYPE_FLOAT32' },
    ],
    data: buf,
  };
}

// A DetectGraspsRequest for points seen from the given camera positions.
function detectRequest(points, viewpoints = [], params = {}) {
  return {
    cloud: {
      cloud: packPoints(points),
      viewpoints: viewpoints.map(([x, y, z]) => ({ position: { x, y, z } })),
    },
    params,
  };
}

class GrpcDetectionClient {
  constructor(address) {
    const pkg = loadPackage();
    this.client = new pkg.DetectionService(address, grpc.credentials.createInsecure(), {
      'grpc.max_receive_message_length': MAX_MESSAGE_BYTES,
      'grpc.max_send_message_length': MAX_MESSAGE_BYTES,
    });
  }

  detect(request, timeoutS = 60) {
    const deadline = new Date(Date.now() + timeoutS * 1000);
    return new Promise((resolve, reject) => {
      this.client.DetectGrasps(request, { deadline }, (err, resp) => {
        if (err) {
          const e = new Error(`${grpc.status[err.code]}: ${err.details}`);
          e.code = grpc.status[err.code];
          reject(e);
        } else resolve(resp);
      });
    });
  }

  close() {
    this.client.close();
  }
}

class HttpDetectionClient {
  constructor(url) {
    this.url = url.replace(/\/$/, '');
  }

  async detect(request, timeoutS = 60) {
    // JSON mapping: bytes travel as base64.
    const body = JSON.parse(JSON.stringify(request, (k, v) =>
      v && v.type === 'Buffer' ? Buffer.from(v.data).toString('base64') : v));
    const resp = await fetch(`${this.url}/v1/grasps:detect`, {
      method: 'POST',
      headers: { 'content-type': 'application/json', 'x-server-timeout': String(timeoutS) },
      body: JSON.stringify(body),
      signal: AbortSignal.timeout((timeoutS + 5) * 1000),
    });
    const doc = await resp.json();
    if (!resp.ok) {
      const e = new Error(`${doc.error.status}: ${doc.error.message}`);
      e.code = doc.error.status;
      e.httpStatus = resp.status;
      throw e;
    }
    return doc;
  }

  close() {}
}

// Approach, binormal and axis of a grasp: the columns of its orientation's rotation matrix.
function graspAxes(grasp) {
  const q = grasp.pose.orientation;
  const [x, y, z, w] = [q.x || 0, q.y || 0, q.z || 0, q.w || 0];
  return {
    approach: [1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w)],
    binormal: [2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)],
    axis: [2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)],
  };
}

module.exports = { GrpcDetectionClient, HttpDetectionClient, detectRequest, packPoints, graspAxes };
