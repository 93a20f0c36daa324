// The relay's side of the serial link: frames in, answers out, packets on the radio.
'use strict';
const { test } = require('node:test');
const assert = require('node:assert/strict');
const { frame, RADIO_QUEUE, RADIO_MAX } = require('./shim');
const { lab, wheels, commands, replies } = require('./lab');

// Random 31-bit integers from a linear congruential generator: the same bytes every run.
function lcg(seed) {
  return () => {
    seed = (seed * 1103515245 + 12345) & 0x7fffffff;
    return seed;
  };
}

test('the relay sets up USB serial, the radio group and the default band', () => {
  const { relay, cars } = lab();
  assert.equal(relay.group, 42);
  assert.equal(relay.band, 76);
  for (const c of cars) assert.equal(c.group, 42);
  for (const c of cars) assert.equal(c.band, 76);
  assert.ok(relay.calls.some((c) => c[0] === 'redirectToUSB'));
  assert.ok(relay.calls.some((c) => c[0] === 'setBaudRate' && c[1] === 115200));
  assert.ok(relay.rxCapacity >= 2 * 96, 'the receive buffer holds two whole frames');
});

test('a motor frame is acked, sent by radio and drives the right car', () => {
  const { ether, relay, cars } = lab();
  relay.hostWrite('$17,M,0,120,-80*608A\n'); // the example of docs/protocol.md
  ether.run(30);
  assert.equal(relay.hostRead()[0], '$17,A*85C6');
  const sent = commands(relay);
  assert.equal(sent.length, 1);
  const b = sent[0].bytes;
  assert.deepEqual([b[0], b[1], b[4], b[5], b[6]], [0xa7, 1, 0, 17, 0], 'magic, type, robot, host seq');
  assert.equal(b[2] + 256 * b[3], relay.context.TOKEN, 'the link token');
  assert.equal(b.length, 14);
  assert.deepEqual(wheels(cars[0]), [120, -80]);
  assert.deepEqual(cars[0].motors, [120, 0, 0, 80], 'forward/back channels per wheel');
  assert.deepEqual(wheels(cars[1]), [0, 0], 'the other car stays still');
});

test('ping is answered with uptime, radio group and band', () => {
  const { ether, relay } = lab();
  relay.hostWrite(frame(3, 'P'));
  ether.run(5);
  const [r] = replies(relay);
  assert.equal(r.seq, 3);
  assert.equal(r.type, 'R');
  assert.deepEqual(r.args.slice(1), [42, 76]);
  assert.ok(r.args[0] > 0 && r.args[0] <= ether.now);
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
    frame(9, 'C,0,1,2,3,4,5'), // one colour short
    frame(9, 'F,84'), // no such band
    frame(9, 'Z'), // unknown type
    frame(9, 'T,1000'), // emulator-only
    frame(10, 'W,0,125000,725000,0'), // emulator-only
    frame(11, 'H,0,1,0'), // relay-to-host only
    '$' + '1'.repeat(200) + '\n', // oversized
  ];
  for (const b of bad) relay.hostWrite(b);
  ether.run(60);
  const got = replies(relay);
  assert.equal(commands(relay).length, 0, 'no radio packet');
  assert.equal(got.length, bad.length, 'one answer per line');
  for (const r of got) assert.equal(r.type, 'E');
  const has = (seq, code) => got.some((r) => r.seq === seq && r.args[0] === code);
  assert.ok(has(9, 3), 'bad argument keeps the seq');
  assert.ok(has(9, 2), 'unknown type');
  assert.ok(has(9, 5) && has(10, 5), 'T and W are unsupported on hardware');
  assert.ok(has(11, 5), 'H is the relay\'s');
  assert.equal(got.filter((r) => r.seq === 0 && r.args[0] === 1).length, 4, 'bad frames with seq 0');
});

test('an over-long line, then a ping, is answered', () => {
  for (const len of [200, 300, 2000]) {
    const { ether, relay } = lab(1);
    relay.hostWrite('$' + '7'.repeat(len) + '\n');
    relay.hostWrite(frame(5, 'P'));
    ether.run(len / 5 + 50);
    const got = replies(relay);
    const pong = got.find((r) => r.type === 'R');
    assert.ok(pong, `${len} bytes: no pong in ${JSON.stringify(got)}`);
    assert.equal(pong.seq, 5);
    assert.ok(got.every((r) => r.type === 'R' || (r.type === 'E' && r.args[0] === 1 && r.seq === 0)), JSON.stringify(got));
    // And it keeps answering.
    relay.hostWrite(frame(6, 'P'));
    ether.run(20);
    assert.deepEqual(replies(relay).map((r) => [r.seq, r.type]), [[6, 'R']]);
  }
});

test('a line that lost its newline: the next frame\'s $ starts afresh', () => {
  const { ether, relay } = lab(1);
  relay.hostWrite(frame(3, 'M,0,1,1').slice(0, 7) + frame(8, 'P'));
  ether.run(20);
  const got = replies(relay);
  assert.deepEqual(got.map((r) => [r.seq, r.type]), [[0, 'E'], [8, 'R']]);
  assert.deepEqual(got[0].args, [1], 'the broken line is refused as a bad frame');
  assert.equal(commands(relay).length, 0);
});

test('a receive buffer that overflows drops bytes, and the relay answers the next frame', () => {
  const ether = new (require('./shim').Ether)();
  const relay = ether.load(require('./lab').RELAY, { RX_BUFFER: 20 });
  ether.run(2);
  relay.hostWrite('$' + '7'.repeat(500) + '\n');
  ether.run(100);
  assert.ok(relay.rxDropped > 0, 'the ring overflowed');
  relay.hostWrite(frame(8, 'P'));
  ether.run(20);
  const got = replies(relay);
  assert.ok(got.some((r) => r.type === 'R' && r.seq === 8), JSON.stringify(got));
});

test('frames split across reads and run together in one burst are all answered', () => {
  const { ether, relay } = lab(3);
  let burst = '';
  for (let i = 1; i <= 12; i++) burst += frame(i, `M,${i % 3},${i},${-i}`);
  relay.hostWrite(burst);
  ether.run(100);
  assert.deepEqual(replies(relay).map((r) => [r.seq, r.type]), Array.from({ length: 12 }, (_, i) => [i + 1, 'A']));
});

test('radio packets are rate-limited and coalesced: no receiver queue overflows', () => {
  const { ether, relay, cars } = lab(3);
  // A burst from the host: 60 motor frames for 3 robots at once.
  let seq = 1;
  for (let i = 0; i < 20; i++) {
    for (let k = 0; k < 3; k++) relay.hostWrite(frame(seq++, `M,${k},${10 * i + k},${-(10 * i + k)}`));
  }
  ether.run(300);
  assert.equal(replies(relay).length, 60);
  const t = relay.sent.map((p) => p.t);
  for (let i = 1; i < t.length; i++) assert.ok(t[i] - t[i - 1] >= 6, `packets ${t[i - 1]} and ${t[i]} too close`);
  assert.ok(commands(relay).length < 60, 'superseded commands were coalesced');
  for (const c of cars) assert.equal(c.radioDropped, 0);
  for (let k = 0; k < 3; k++) assert.deepEqual(wheels(cars[k]), [190 + k, -(190 + k)], 'the latest command wins');
});

test('without the rate limit a receiver drops packets (the shim models the 4-packet queue)', () => {
  const { ether, relay, cars } = lab(1);
  for (let i = 0; i < 10; i++) relay.context.radio.sendBuffer(relay.call('motorPacket', 0, i, i, i));
  ether.run(1);
  assert.equal(cars[0].radioDropped, 10 - RADIO_QUEUE);
});

test('sendBuffer sends at most 19 bytes, and every relay packet fits', () => {
  const { ether, relay, cars } = lab(1);
  const long = relay.context.pins.createBuffer(25);
  long.fill(7);
  relay.context.radio.sendBuffer(long);
  assert.equal(relay.sent.at(-1).bytes.length, RADIO_MAX);
  relay.hostWrite(frame(1, 'M,0,-255,255') + frame(2, 'C,0,1,2,3,4,5,6') + frame(3, 'S') + frame(4, 'F,25'));
  ether.run(1200);
  for (const p of relay.sent) assert.ok(p.bytes.length <= RADIO_MAX);
  assert.ok(cars[0].radioDropped === 0);
});

test('10,000 random lines: no exception, no radio packet', () => {
  const { ether, relay } = lab(1);
  const rnd = lcg(12345);
  const alphabet = '$*0123456789ABCDEF,-MSLCFPTZ\r';
  for (let i = 0; i < 10000; i++) {
    const len = rnd() % 120;
    let s = '';
    for (let j = 0; j < len; j++) s += i % 2 ? alphabet[rnd() % alphabet.length] : String.fromCharCode(rnd() % 256);
    relay.call('handleLine', s.replace(/\n/g, ''));
  }
  ether.run(30);
  assert.equal(commands(relay).length, 0);
});

test('random bytes on the wire, then a ping: answered', () => {
  const { ether, relay } = lab(1);
  const rnd = lcg(99);
  let junk = '';
  for (let i = 0; i < 3000; i++) junk += String.fromCharCode(rnd() % 256);
  relay.hostWrite(junk + '\n');
  ether.run(400);
  relay.hostRead();
  relay.hostWrite(frame(77, 'P'));
  ether.run(20);
  assert.deepEqual(replies(relay).map((r) => [r.seq, r.type]), [[77, 'R']]);
  assert.equal(commands(relay).length, 0, 'junk drove nothing');
});
