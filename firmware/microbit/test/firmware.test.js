'use strict';
const { test } = require('node:test');
const assert = require('node:assert/strict');
const path = require('node:path');
const { Ether, frame, RADIO_QUEUE } = require('./shim');

const RELAY = path.join(__dirname, '..', 'relay.ts');
const ROBOT = path.join(__dirname, '..', 'robot.ts');

function lab(robots = 2) {
  const ether = new Ether();
  const relay = ether.load(RELAY);
  const cars = [];
  for (let k = 0; k < robots; k++) cars.push(ether.load(ROBOT, { ROBOT_ID: k }));
  ether.run(5);
  return { ether, relay, cars };
}

// The last motor write of a car as [left, right] in -255..255.
function wheels(car) {
  const w = car.i2c.filter((x) => x.addr === 0x01 && x.bytes[0] === 0x02).pop();
  assert.ok(w, 'no motor write');
  assert.equal(w.bytes.length, 5);
  return [w.bytes[1] - w.bytes[2], w.bytes[3] - w.bytes[4]];
}

test('both ends set the radio group explicitly, the relay sets up USB serial', () => {
  const { relay, cars } = lab();
  assert.equal(relay.group, 42);
  for (const c of cars) assert.equal(c.group, 42);
  assert.ok(relay.calls.some((c) => c[0] === 'redirectToUSB'));
  assert.ok(relay.calls.some((c) => c[0] === 'setBaudRate' && c[1] === 115200));
  assert.ok(relay.rxBufferSize >= 96, 'the RX buffer holds a whole frame');
});

test('a motor frame is acked, sent by radio and drives the right car', () => {
  const { ether, relay, cars } = lab();
  relay.hostWrite('$17,M,0,120,-80*608A\n'); // the example of docs/protocol.md
  ether.run(30);
  assert.deepEqual(relay.hostRead(), ['$17,A*85C6']);
  assert.equal(relay.sent.length, 1);
  assert.ok(relay.sent[0].bytes.length <= 18);
  assert.deepEqual(wheels(cars[0]), [120, -80]);
  const w = cars[0].i2c.at(-1).bytes;
  assert.deepEqual(w, [0x02, 120, 0, 0, 80], 'forward/back channels per wheel');
  assert.deepEqual(wheels(cars[1]), [0, 0], 'the other car stays still');
});

test('ping is answered with a pong', () => {
  const { ether, relay } = lab();
  relay.hostWrite(frame(3, 'P'));
  ether.run(2);
  const [line] = relay.hostRead();
  assert.match(line, /^\$3,R,\d+,42\*[0-9A-F]{4}$/);
});

test('corrupted and malformed frames are refused and send nothing', () => {
  const { ether, relay } = lab();
  const good = frame(9, 'M,0,100,100');
  const bad = [
    good.replace('100,100', '100,101'), // payload changed
    good.slice(0, 8) + '\n', // truncated
    good.replace('$', '#'),
    frame(9, 'M,0,256,0'), // out of range
    frame(9, 'M,0,010,0'), // not canonical
    frame(9, 'Z'), // unknown type
    frame(9, 'T,1000'), // emulator-only
    frame(10, 'W,0,125000,725000,0'), // emulator-only
    '$' + '1'.repeat(200) + '\n', // oversized
  ];
  for (const b of bad) relay.hostWrite(b);
  ether.run(40);
  const lines = relay.hostRead();
  assert.equal(relay.sent.length, 0, 'no radio packet');
  assert.ok(lines.length >= 8, lines.join(' | '));
  for (const l of lines) assert.match(l, /^\$\d+,E,\d\*[0-9A-F]{4}$/);
  assert.ok(lines.includes(frame(9, 'E,3').trim()), 'bad argument keeps the seq');
  assert.ok(lines.includes(frame(9, 'E,2').trim()), 'unknown type');
  assert.ok(lines.includes(frame(9, 'E,5').trim()), 'T is unsupported on hardware');
  assert.ok(lines.includes(frame(10, 'E,5').trim()), 'W is unsupported on hardware');
  assert.ok(lines.includes(frame(0, 'E,1').trim()), 'bad frame with seq 0');
});

test('radio packets are rate-limited and coalesced: no receiver queue overflows', () => {
  const { ether, relay, cars } = lab(3);
  // A burst from the host: 60 motor frames for 3 robots at once.
  let seq = 1;
  for (let i = 0; i < 20; i++) {
    for (let k = 0; k < 3; k++) relay.hostWrite(frame(seq++, `M,${k},${10 * i + k},${-(10 * i + k)}`));
  }
  ether.run(200);
  const acks = relay.hostRead();
  assert.equal(acks.length, 60);
  const t = relay.sent.map((p) => p.t);
  for (let i = 1; i < t.length; i++) assert.ok(t[i] - t[i - 1] >= 6, `packets ${t[i - 1]} and ${t[i]} too close`);
  assert.ok(relay.sent.length < 60, 'superseded commands were coalesced');
  for (const c of cars) assert.equal(c.radioDropped, 0);
  for (let k = 0; k < 3; k++) assert.deepEqual(wheels(cars[k]), [190 + k, -(190 + k)], 'the latest command wins');
});

test('without the rate limit the receiver would drop packets (the shim models the 4-packet queue)', () => {
  const { ether, relay, cars } = lab(1);
  for (let i = 0; i < 10; i++) relay.context.radio.sendBuffer(relay.call('motorPacket', 0, i, i));
  ether.run(1);
  assert.equal(cars[0].radioDropped, 10 - RADIO_QUEUE);
});

test('a car stops by itself when no valid command came for 300 ms', () => {
  const { ether, relay, cars } = lab(1);
  relay.hostWrite(frame(1, 'M,0,200,200'));
  ether.run(40); // the relay's loop runs every ~20 ms: radio latency up to ~26 ms
  assert.deepEqual(wheels(cars[0]), [200, 200]);
  const commandedAt = cars[0].i2c.at(-1).t;
  // Refreshes every 100 ms keep it going.
  for (let i = 2; i < 6; i++) {
    ether.run(100);
    relay.hostWrite(frame(i, 'M,0,200,200'));
  }
  ether.run(40);
  assert.deepEqual(wheels(cars[0]), [200, 200]);
  const last = cars[0].i2c.at(-1).t;
  assert.ok(last > commandedAt + 350);
  ether.run(400);
  assert.deepEqual(wheels(cars[0]), [0, 0]);
  const stoppedAt = cars[0].i2c.at(-1).t;
  assert.ok(stoppedAt - last >= 250 && stoppedAt - last <= 300, `stopped ${stoppedAt - last} ms after`);
});

test('stop all stops every car at once; LED colours reach the marker', () => {
  const { ether, relay, cars } = lab(2);
  relay.hostWrite(frame(1, 'M,0,100,100'));
  relay.hostWrite(frame(2, 'M,1,-100,100'));
  relay.hostWrite(frame(3, 'L,1,255,0,0'));
  ether.run(40);
  assert.deepEqual(wheels(cars[1]), [-100, 100]);
  assert.equal(cars[1].strips[0].pin, 'P12');
  assert.equal(cars[1].strips[0].color, 0xff0000);
  assert.equal(cars[0].strips[0].color, 0, 'LED frames are per robot');
  relay.hostWrite(frame(4, 'S'));
  ether.run(40);
  for (const c of cars) assert.deepEqual(wheels(c), [0, 0]);
  assert.deepEqual(relay.hostRead(), [frame(1, 'A'), frame(2, 'A'), frame(3, 'A'), frame(4, 'A')].map((s) => s.trim()));
});

test('a car ignores packets for other robots and damaged packets', () => {
  const { ether, relay, cars } = lab(2);
  const p = relay.call('motorPacket', 1, 50, 50);
  cars[0].call('handlePacket', p, ether.now);
  assert.deepEqual(wheels(cars[0]), [0, 0]);
  for (let i = 0; i < p.length; i++) {
    for (const x of [1, 0x80, 0xff]) {
      const q = p.slice();
      q[i] ^= x;
      cars[1].call('handlePacket', q, ether.now);
    }
  }
  assert.deepEqual(wheels(cars[1]), [0, 0], 'no damaged packet was taken');
  cars[1].call('handlePacket', p, ether.now);
  assert.deepEqual(wheels(cars[1]), [50, 50]);
});

test('10,000 random lines: no exception, no radio packet', () => {
  const { ether, relay } = lab(1);
  let seed = 12345;
  const rnd = () => {
    seed = (seed * 1103515245 + 12345) & 0x7fffffff;
    return seed;
  };
  const alphabet = '$*0123456789ABCDEF,-MSLPTZ\r';
  for (let i = 0; i < 10000; i++) {
    const len = rnd() % 120;
    let s = '';
    for (let j = 0; j < len; j++) s += i % 2 ? alphabet[rnd() % alphabet.length] : String.fromCharCode(rnd() % 256);
    relay.call('handleLine', s.replace(/\n/g, ''));
  }
  ether.run(30);
  assert.equal(relay.sent.length, 0);
});
