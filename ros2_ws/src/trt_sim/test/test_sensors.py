"""Sensor models (sec. 2.2): reproducible, ideal = truth, bias statistics."""
import math

import numpy as np

from trt_sim.linearize import U2_THESIS
from trt_sim.sensors import (
    Hmc5883l,
    Mpu6050,
    Ms5611,
    SensorSuite,
    altitude_from_pressure,
    pressure_from_altitude,
    specific_force,
)
from trt_sim.simulator import Simulator, initial_state
from trt_sim.trim import trim


def _run(params, seed, ideal=False, n=50):
    sim = Simulator(params)
    sim.reset(initial_state((0, 0, 2.0), (0.1, -0.05, 0.3), omega=(0.2, -0.1, 0.05)))
    suite = SensorSuite(params, seed=seed, ideal=ideal)
    out = []
    for _ in range(n):
        sim.step(np.array(U2_THESIS), 3)
        out.append(suite.sample(sim, 1 / 300))
    return sim, out


def test_same_seed_identical(params):
    _, a = _run(params, 7)
    _, b = _run(params, 7)
    _, c = _run(params, 8)
    for key in ('gyro', 'accel', 'mag', 'pressure'):
        assert all(np.array_equal(x[key], y[key]) for x, y in zip(a, b))
    assert not all(np.array_equal(x['gyro'], y['gyro']) for x, y in zip(a, c))


def test_ideal_is_truth(params):
    sim, out = _run(params, 3, ideal=True, n=1)
    r = out[-1]
    assert np.array_equal(r['gyro'], sim.omega)
    assert np.allclose(r['accel'], sim.specific_force_body, atol=0)
    assert np.allclose(r['mag'], sim.params.sensors.mag.earth_field @ _dcm(sim), atol=1e-18)
    assert math.isclose(r['baro_altitude'], sim.position[2], abs_tol=1e-6)


def _dcm(sim):
    from trt_sim.rotations import dcm_from_quat
    return dcm_from_quat(sim.quaternion)


def test_gyro_at_rest_mean_is_bias(params):
    imu = Mpu6050(params, seed=11)
    b0 = imu.gyro_bias.copy()
    n, dt = 20000, 1 / 300
    g = np.array([imu.measure(np.zeros(3), [0, 0, params.g], dt)[0] for _ in range(n)])
    c = params.sensors.imu
    # noise std per sample and the bias random walk over the run bound the mean's deviation
    tol = 5 * c.gyro_noise_density / math.sqrt(dt) / math.sqrt(n) + \
        3 * c.gyro_bias_walk * math.sqrt(n * dt) + c.gyro_lsb
    assert np.all(np.abs(g.mean(axis=0) - b0) < tol)
    assert np.all(np.abs(b0) > 0)  # a bias is really there
    assert np.allclose(np.unique(np.round(g / c.gyro_lsb, 6)) % 1, 0)  # quantised


def test_accel_hover_reads_g_and_range_clip(params):
    sim = Simulator(params)
    sim.step(trim(params).u0, 10)
    assert np.allclose(sim.specific_force_body, [0, 0, params.g], atol=1e-9)
    imu = Mpu6050(params, seed=0)
    _, acc = imu.measure(np.zeros(3), [200.0, 0, 0], 1e-3)
    assert math.isclose(acc[0], params.sensors.imu.accel_range, rel_tol=1e-3)
    assert np.allclose(specific_force([1, 0, 0, 0], [0, 0, -params.g], params.g), 0.0)


def test_magnetometer_rotates_field(params):
    m = Hmc5883l(params, ideal=True)
    q_yaw90 = np.array([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])
    b = params.sensors.mag.earth_field
    assert np.allclose(m.measure(q_yaw90), [b[1], -b[0], b[2]], atol=1e-18)
    noisy = Hmc5883l(params, seed=5)
    assert not np.array_equal(noisy.measure([1, 0, 0, 0]), b)


def test_baro_isa(params):
    bp = params.sensors.baro
    assert math.isclose(float(pressure_from_altitude(0.0, bp)), 101325.0)
    # ISA: 1000 m is 89875 Pa
    assert abs(float(pressure_from_altitude(1000.0, bp)) - 89874.6) < 1.0
    for h in (-50.0, 0.0, 2.0, 350.0):
        assert math.isclose(float(altitude_from_pressure(pressure_from_altitude(h, bp), bp)),
                            h, abs_tol=1e-6)
    baro = Ms5611(params, seed=1)
    alts = [baro.altitude(baro.measure(2.0)) for _ in range(2000)]
    assert abs(np.mean(alts) - 2.0) < 0.02 and 0.03 < np.std(alts) < 0.3


def test_quantise_float_is_the_array_quantiser_bit_for_bit():
    from trt_sim.sensors import _quantise, _quantise_float
    lsb, fs = 0.001, 2.0
    rng = np.random.default_rng(4)
    special = [0.0, -0.0, 1e-9, -1e-9, 0.4 * lsb, -0.4 * lsb, 2.5 * lsb, -2.5 * lsb,
               3.5 * lsb, fs, -fs, 1.5 * fs, -7 * fs, math.inf, -math.inf, math.nan]
    values = np.concatenate([special, rng.normal(0, 1, 3000), rng.uniform(-3, 3, 3000),
                             (rng.integers(-2000, 2000, 500) + 0.5) * lsb])
    ref = _quantise(values, lsb, fs)
    got = np.array([_quantise_float(v, lsb, fs) for v in values.tolist()])
    assert np.array_equal(got, ref, equal_nan=True)
    assert np.array_equal(np.signbit(got), np.signbit(ref))     # -0.0 stays -0.0


def test_imu_scalar_path_is_the_array_model_bit_for_bit(params):
    """Mpu6050.measure equals the array form of the model (same stream, same operations)."""
    from trt_sim.sensors import _quantise
    c = params.sensors.imu
    imu = Mpu6050(params, seed=21)
    ref_rng = np.random.default_rng(21)
    gb, ab = ref_rng.normal(0.0, c.gyro_bias_std, 3), ref_rng.normal(0.0, c.accel_bias_std, 3)
    assert np.array_equal(imu.gyro_bias, gb) and np.array_equal(imu.accel_bias, ab)
    lsb = np.repeat([c.gyro_lsb, c.accel_lsb], 3)
    fs = np.repeat([c.gyro_range, c.accel_range], 3)
    rng = np.random.default_rng(5)
    for k in range(1500):
        scale = (0.0, 1.0, 10.0, 300.0)[k % 4]          # 300: beyond both ranges (clipping)
        w, a = scale * rng.normal(size=3), scale * rng.normal(size=3)
        dt = (1 / 300, 1e-3, 0.02)[k % 3]
        sq = np.sqrt(dt)
        n = ref_rng.standard_normal(12)
        gb = gb + c.gyro_bias_walk * sq * n[0:3]
        ab = ab + c.accel_bias_walk * sq * n[3:6]
        q = _quantise(np.concatenate((w + gb + c.gyro_noise_density / sq * n[6:9],
                                      a + ab + c.accel_noise_density / sq * n[9:12])), lsb, fs)
        gyro, acc = imu.measure(w, list(a), dt)
        assert np.array_equal(gyro, q[:3]) and np.array_equal(acc, q[3:]), k
    assert np.array_equal(imu.gyro_bias, gb) and np.array_equal(imu.accel_bias, ab)


def test_rotate_to_body_is_the_dcm_transpose_product():
    from trt_sim.rotations import dcm_from_quat, rotate_to_body
    rng = np.random.default_rng(6)
    for _ in range(2000):
        q = rng.normal(size=4) * rng.uniform(0.1, 10.0)     # any length: normalised inside
        v = rng.normal(size=3) * 10.0
        ref = dcm_from_quat(q).T @ v
        assert np.allclose(rotate_to_body(q.tolist(), v.tolist()), ref, rtol=0,
                           atol=1e-14 * np.linalg.norm(v))


def test_mag_and_baro_scalar_paths_match_the_array_models(params):
    """Ideal: the closed forms; noisy: the array form of the model, to one LSB at a tie."""
    from trt_sim.rotations import dcm_from_quat
    from trt_sim.sensors import _quantise
    c, b = params.sensors.mag, params.sensors.baro
    rng = np.random.default_rng(7)
    ideal_mag, mag, ref_rng = Hmc5883l(params, ideal=True), Hmc5883l(params, seed=3), \
        np.random.default_rng(3)
    ideal_baro, baro, ref_baro = Ms5611(params, ideal=True), Ms5611(params, seed=4), \
        np.random.default_rng(4)
    exact = 0
    for _ in range(1000):
        q = rng.normal(size=4)
        ref = dcm_from_quat(q).T @ c.earth_field
        assert np.allclose(ideal_mag.measure(q), ref, rtol=0, atol=1e-18)
        ref_q = _quantise(ref + c.noise_std * ref_rng.standard_normal(3), c.lsb, c.range)
        got = mag.measure(q)
        assert np.allclose(got, ref_q, rtol=0, atol=c.lsb * 1.0001)
        exact += np.array_equal(got, ref_q)
        z = rng.uniform(-5.0, 400.0)
        p_ref = float(pressure_from_altitude(np.array([b.ground_altitude + z]), b)[0])
        assert math.isclose(ideal_baro.measure(z), p_ref, rel_tol=1e-14)
        p_q = float(np.round((p_ref + b.noise_std * ref_baro.standard_normal()) / b.lsb) * b.lsb)
        assert math.isclose(baro.measure(z), p_q, abs_tol=b.lsb * 1.0001)
    assert exact >= 990                        # a differing LSB only where rounding ties


def test_quantise_kernel_is_the_float_quantiser_bit_for_bit():
    """The numba quantiser (IMU kernel) rounds, clips and keeps NaN and -0.0 as the float one."""
    from trt_sim.sensors import _quantise_float, _quantise_k
    lsb, fs = 0.001, 2.0
    rng = np.random.default_rng(9)
    special = [0.0, -0.0, 1e-9, -1e-9, 0.4 * lsb, -0.4 * lsb, 0.5 * lsb, -0.5 * lsb,
               2.5 * lsb, -2.5 * lsb, 3.5 * lsb, fs, -fs, 1.5 * fs, math.inf, -math.inf,
               math.nan]
    values = [*special, *rng.normal(0, 1, 3000), *((rng.integers(-2000, 2000, 500) + 0.5) * lsb)]
    for v in values:
        got, ref = _quantise_k(float(v), lsb, fs), _quantise_float(float(v), lsb, fs)
        assert got == ref or (math.isnan(got) and math.isnan(ref)), v
        assert math.copysign(1, got) == math.copysign(1, ref), v
    for v in (0.5, -0.5, 1.5, -1.5, 2.5, -2.5):            # exact halves: to even, both
        assert _quantise_k(v, 1.0, 10.0) == _quantise_float(v, 1.0, 10.0) == 2 * round(v / 2)
        assert math.copysign(1, _quantise_k(v, 1.0, 10.0)) == math.copysign(1, v)


def test_measure_state_is_measure_of_the_specific_force(params):
    """The plant's per-period IMU call equals measure(omega, specific_force(q, a, g)) exactly."""
    from trt_sim.rotations import rotate_to_body, rotate_to_body_k
    rng = np.random.default_rng(10)
    for ideal in (False, True):
        a, b = Mpu6050(params, seed=4, ideal=ideal), Mpu6050(params, seed=4, ideal=ideal)
        for k in range(800):
            x = rng.normal(size=13) * (1.0, 10.0, 100.0)[k % 3]
            x[6:10] = rng.normal(size=4)
            acc = rng.normal(size=3) * 20
            g1, a1 = a.measure(x[10:13], specific_force(x[6:10], acc, params.g), 1 / 300)
            g2, a2 = b.measure_state(x, acc, params.g, 1 / 300)
            assert g1.tobytes() == g2.tobytes() and a1.tobytes() == a2.tobytes(), (ideal, k)
            out = np.empty(3)
            rotate_to_body_k(x[6:10], *acc, out)
            assert out.tolist() == list(rotate_to_body(x[6:10].tolist(), acc.tolist()))
        assert a.gyro_bias.tobytes() == b.gyro_bias.tobytes()


def test_normal_stream_is_the_generator_stream_in_order():
    """take(n) calls give the values of standard_normal(n) calls, across block refills."""
    from trt_sim.sensors import NormalStream
    sizes = [*np.random.default_rng(1).integers(1, 30, 400).tolist(), 100, 1, 250]
    for block in (1, 7, 64, 1200):
        stream, ref = NormalStream(np.random.default_rng(8), block), np.random.default_rng(8)
        for n in sizes:
            assert stream.take(n).tolist() == ref.standard_normal(n).tolist(), (block, n)


def test_sample_state_is_each_model_on_the_same_stream(params):
    """One sample_state call: the models due, bit for bit as measure_state / measure."""
    from trt_sim.sensors import DUE_BARO, DUE_IMU, DUE_MAG
    rng = np.random.default_rng(12)
    for ideal in (False, True):
        suite, ref = SensorSuite(params, seed=6, ideal=ideal), SensorSuite(params, seed=6,
                                                                             ideal=ideal)
        last = np.zeros(10)
        for k in range(600):
            due = k % 8
            x = rng.normal(size=13) * (1.0, 10.0, 100.0)[k % 3]
            x[6:10] = rng.normal(size=4)
            acc = rng.normal(size=3) * 20
            got = suite.sample_state(x, acc, params.g, due, 1 / 300).copy()
            want = last.copy()
            if due & DUE_IMU:
                gyro, accel = ref.imu.measure_state(x, acc, params.g, 1 / 300)
                want[0:3], want[3:6] = gyro, accel
            if due & DUE_MAG:
                want[6:9] = ref.mag.measure(x[6:10])
            if due & DUE_BARO:
                want[9] = ref.baro.measure(x[2])
            assert got.tobytes() == want.tobytes(), (ideal, k)
            last = got
        assert suite.imu.gyro_bias.tobytes() == ref.imu.gyro_bias.tobytes()


def test_altitude_from_a_float_pressure_is_a_float_of_the_array_form(params):
    """The scalar path (the altitude inputs' per-sample call) is the 0-d array form exactly."""
    b = params.sensors.baro
    rng = np.random.default_rng(13)
    for p in rng.uniform(60000.0, 110000.0, 3000).tolist():
        h = altitude_from_pressure(p, b)
        assert type(h) is float
        assert h == float(altitude_from_pressure(np.asarray(p), b))
    assert np.allclose(altitude_from_pressure(pressure_from_altitude(np.array([0.0, 2.0]), b), b),
                       [0.0, 2.0], atol=1e-6)
    assert math.isnan(altitude_from_pressure(-1.0, b))         # not complex
    assert math.isnan(altitude_from_pressure(math.nan, b))
