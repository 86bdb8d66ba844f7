//! The validation canary itself: a clean run records nothing; a deliberately invalid call is
//! caught and reported.
mod common;

#[test]
fn canary_is_silent_on_valid_work() {
    let ctx = common::gpu();
    assert!(ctx.validation(), "tests must run with validation on");
    let buf =
        ctx.upload_buffer("ok", ash::vk::BufferUsageFlags::STORAGE_BUFFER, &[7u8; 64]).unwrap();
    assert_eq!(ctx.read_buffer(&buf).unwrap(), vec![7u8; 64]);
    drop(buf);
    common::finish(ctx);
}

#[test]
fn canary_catches_an_invalid_call() {
    let ctx = common::gpu();
    ctx.make_invalid_call_for_canary_test();
    let msgs = ctx.canary().take();
    assert!(!msgs.is_empty(), "the invalid call went unreported");
    assert!(
        msgs.iter().any(|m| m.contains("VkBufferCreateInfo") && m.contains("usage")),
        "unexpected messages: {msgs:#?}"
    );
    let caught = std::panic::catch_unwind(|| {
        let ctx = common::gpu();
        ctx.make_invalid_call_for_canary_test();
        common::finish(ctx);
    });
    assert!(caught.is_err(), "finish() must fail a test that produced validation messages");
    common::finish(ctx);
}
