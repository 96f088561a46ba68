//! The Vulkan layer itself: validation messages are caught (so the other tests' "clean" means
//! something), timestamps measure time, devices are chosen as documented.

mod common;

use shadowguide::vk::{list_devices, validation_layer_installed, Buffer, Context, ContextOptions, Profiler};

#[test]
fn validation_messages_are_counted() {
    if !validation_layer_installed() {
        assert!(std::env::var("CI").is_err(), "CI must have the validation layer");
        eprintln!("VK_LAYER_KHRONOS_validation not installed: skipping");
        return;
    }
    let ctx = common::gpu();
    assert_eq!(ctx.validation().problems(), 0);
    // A zero-sized buffer is invalid usage: the layer must say so and we must count it.
    let info = ash::vk::BufferCreateInfo::default().size(0).usage(ash::vk::BufferUsageFlags::STORAGE_BUFFER);
    let result = unsafe { ctx.device().create_buffer(&info, None) };
    if let Ok(b) = result {
        unsafe { ctx.device().destroy_buffer(b, None) };
    }
    assert!(ctx.validation().problems() >= 1, "the invalid call went unnoticed");
}

#[test]
fn buffers_round_trip_and_zero_fill() {
    let ctx = common::gpu();
    let data: Vec<u32> = (0..100_000).map(|i| i * 7 + 3).collect();
    let b = Buffer::from_slice(&ctx, "round trip", &data).unwrap();
    assert_eq!(b.read::<u32>(&ctx, data.len()).unwrap(), data);
    let z = Buffer::zeroed(&ctx, "zeros", 4096).unwrap();
    assert!(z.read::<u32>(&ctx, 1024).unwrap().iter().all(|&w| w == 0));
    assert!(b.read::<u32>(&ctx, data.len() + 1).is_err(), "reading past the end must fail");
    common::assert_validation_clean(&ctx);
}

#[test]
fn profiler_times_a_pass() {
    let ctx = common::gpu();
    let big = Buffer::zeroed(&ctx, "big", 64 << 20).unwrap();
    let other = Buffer::zeroed(&ctx, "other", 64 << 20).unwrap();
    let mut profiler = Profiler::new(&ctx, 4).unwrap();
    ctx.submit_profiled(&mut profiler, |rec| {
        rec.begin_pass("copy 64 MiB");
        rec.copy(&big, &other, 64 << 20);
        rec.end_pass();
        rec.begin_pass("nothing");
        rec.end_pass();
    })
    .unwrap();
    let times = profiler.results().unwrap();
    assert_eq!(times.len(), 2);
    assert_eq!(times[0].name, "copy 64 MiB");
    assert!(times[0].ms > 0.0 && times[0].ms < 10_000.0, "{times:?}");
    assert!(times[1].ms <= times[0].ms, "an empty pass took longer than a 64 MiB copy: {times:?}");
    common::assert_validation_clean(&ctx);
}

#[test]
fn device_choice_by_index_and_name() {
    // Its own contexts, one GPU test at a time all the same: beside another test's lavapipe device
    // this one crashed tests/vulkan.rs once in CI (SIGSEGV), as common::GPU_TESTS says devices do.
    common::hold_the_gpu();
    let devices = list_devices().unwrap();
    let usable = devices.iter().find(|d| d.unsupported.is_none()).expect("a usable device");
    let by_index = Context::new(&ContextOptions { validate: false, device: Some(usable.index.to_string()) }).unwrap();
    assert_eq!(by_index.info().name, usable.name);
    let fragment = usable.name.split_whitespace().next().unwrap().to_uppercase();
    let by_name = Context::new(&ContextOptions { validate: false, device: Some(fragment) }).unwrap();
    assert_eq!(by_name.info().name, usable.name);
    let err = Context::new(&ContextOptions { validate: false, device: Some("no such device zzz".into()) })
        .err()
        .expect("a device that does not exist must be an error");
    assert!(format!("{err:#}").contains("no Vulkan device matches"), "{err:#}");
}
