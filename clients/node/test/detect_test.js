// node test/detect_test.js GRPC_ADDRESS HTTP_URL
// Against a live detection service: the same grasps over gRPC and HTTP, and a clear error for
// bad input on both. Exits non-zero on any failure.
'use strict';

const assert = require('assert');
const { GrpcDetectionClient, HttpDetectionClient, detectRequest, graspAxes } = require('../graspd');

// Points on the visible faces of a 5 x 7 x 10 cm box standing at the origin, seen from above.
function boxPoints() {
  const pts = [];
  const step = 0.0025;
  for (let x = -0.025; x <= 0.025; x += step) {
    for (let y = -0.035; y <= 0.035; y += step) pts.push([x, y, 0.1]);
    for (let z = 0; z <= 0.1; z += step) pts.push([x, -0.035, z]);
  }
  for (let y = -0.035; y <= 0.035; y += step) {
    for (let z = 0; z <= 0.1; z += step) pts.push([0.025, y, z]);
  }
  return pts;
}

async function main() {
  const [grpcAddress, httpUrl] = process.argv.slice(2);
  assert(grpcAddress && httpUrl, 'usage: detect_test.js GRPC_ADDRESS HTTP_URL');
  const request = detectRequest(boxPoints(), [[0.4, -0.4, 0.5]], { numSamples: 30, seed: '3' });
  const viaGrpc = new GrpcDetectionClient(grpcAddress);
  const viaHttp = new HttpDetectionClient(httpUrl);
  const a = await viaGrpc.detect(request);
  const b = await viaHttp.detect(request);
  assert(a.grasps.length > 0, 'no grasps over gRPC');
  assert.strictEqual(a.grasps.length, b.grasps.length, 'gRPC and HTTP disagree on the count');
  for (let i = 0; i < a.grasps.length; i++) {
    assert(Math.abs(a.grasps[i].score - b.grasps[i].score) < 1e-9, `score ${i} differs`);
    const pa = a.grasps[i].pose.position;
    const pb = b.grasps[i].pose.position;
    for (const k of ['x', 'y', 'z']) assert(Math.abs((pa[k] || 0) - (pb[k] || 0)) < 1e-9);
  }
  const axes = graspAxes(a.grasps[0]);
  const norm = Math.hypot(...axes.approach);
  assert(Math.abs(norm - 1) < 1e-6, 'approach is not a unit vector');

  const bad = detectRequest([[0, 0, 0]], [], {});
  bad.cloud.cloud.fields = bad.cloud.cloud.fields.slice(0, 2); // no z
  for (const client of [viaGrpc, viaHttp]) {
    await assert.rejects(client.detect(bad), (e) => {
      assert.strictEqual(e.code, 'INVALID_ARGUMENT');
      assert(e.message.includes("'z'"), e.message);
      return true;
    });
  }
  viaGrpc.close();
  console.log(JSON.stringify({ grasps: a.grasps.length, best_score: a.grasps[0].score, ok: true }));
}

main().catch((e) => {
  console.error(e);
  process.exit(1);
});
