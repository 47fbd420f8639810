//! Validation of a control request as it arrives: every field is checked before the daemon
//! sees a [`Request`], and a bad one becomes an error [`Response`] that names the problem.
//! Pure: no iceoryx2, no clock.

use super::payload::{ControlRequestPayload, PATH_CAPACITY, checked_len};
use super::types::{Cell, ErrorCode, GridSize, Request, RequestKind, Response};
use iceoryx2_bb_container::vector::Vector;

/// Decodes and checks `payload` against the grid the daemon currently drives on.
/// `grid` is `None` when no grid is known (no model, no configuration yet): then cells are
/// checked against the wire limit only, and the daemon decides.
pub fn validate(
    payload: &ControlRequestPayload,
    grid: Option<GridSize>,
) -> Result<Request, Response> {
    let Some(kind) = RequestKind::from_code(payload.kind) else {
        return Err(Response::rejected(
            ErrorCode::BadRequest,
            format!("unknown request kind code {}", payload.kind),
        ));
    };
    Ok(match kind {
        RequestKind::Status => Request::Status,
        RequestKind::Teach => Request::Teach,
        RequestKind::Stop => Request::Stop,
        RequestKind::Auto => Request::Auto,
        RequestKind::Halt => Request::Halt,
        RequestKind::Reset => Request::Reset,
        RequestKind::Block => Request::Block(cell_in_grid(payload, grid)?),
        RequestKind::Unblock => Request::Unblock(cell_in_grid(payload, grid)?),
        RequestKind::LoadModel => Request::LoadModel(model_path(payload)?),
        RequestKind::CaptureOn => Request::CaptureOn,
        RequestKind::CaptureOff => Request::CaptureOff,
    })
}

fn cell_in_grid(payload: &ControlRequestPayload, grid: Option<GridSize>) -> Result<Cell, Response> {
    let cell = Cell::from(payload.cell);
    let limit = grid.unwrap_or(GridSize::new(
        super::payload::MAX_GRID_SIDE,
        super::payload::MAX_GRID_SIDE,
    ));
    if !limit.contains(cell) {
        return Err(Response::rejected(
            ErrorCode::CellOutOfGrid,
            format!(
                "cell {cell} is outside the {limit} grid (columns 0..{}, rows 0..{})",
                limit.cols, limit.rows
            ),
        ));
    }
    Ok(cell)
}

fn model_path(payload: &ControlRequestPayload) -> Result<String, Response> {
    let len = checked_len("path", &payload.path).map_err(|_| {
        Response::rejected(
            ErrorCode::PathTooLong,
            format!(
                "the model path claims {} bytes, the limit is {PATH_CAPACITY}",
                payload.path.len()
            ),
        )
    })?;
    if len == 0 {
        return Err(Response::rejected(
            ErrorCode::PathEmpty,
            "the model path is empty",
        ));
    }
    let bytes = payload.path.as_slice();
    let path = std::str::from_utf8(bytes).map_err(|e| {
        Response::rejected(
            ErrorCode::PathNotUtf8,
            format!(
                "the model path is not valid UTF-8 (invalid byte 0x{:02x} at offset {})",
                bytes[e.valid_up_to()],
                e.valid_up_to()
            ),
        )
    })?;
    if path.contains('\0') {
        return Err(Response::rejected(
            ErrorCode::BadRequest,
            "the model path contains a NUL byte",
        ));
    }
    if !path.starts_with('/') {
        return Err(Response::rejected(
            ErrorCode::BadRequest,
            format!(
                "the model path {path:?} is not absolute (the daemon's working directory is not yours)"
            ),
        ));
    }
    Ok(path.to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diag::payload::boxed_default;

    fn payload(kind: RequestKind) -> Box<ControlRequestPayload> {
        let mut p = boxed_default::<ControlRequestPayload>();
        p.kind = kind.code();
        p
    }

    #[test]
    fn every_plain_request_round_trips_through_the_wire() {
        let grid = Some(GridSize::new(10, 8));
        let requests = [
            Request::Status,
            Request::Teach,
            Request::Stop,
            Request::Auto,
            Request::Halt,
            Request::Reset,
            Request::Block(Cell::new(9, 7)),
            Request::Unblock(Cell::new(0, 0)),
            Request::LoadModel("/var/lib/apprentice/jörg.json".into()),
            Request::CaptureOn,
            Request::CaptureOff,
        ];
        for r in requests {
            let mut p = boxed_default::<ControlRequestPayload>();
            p.write(&r).unwrap();
            assert_eq!(validate(&p, grid), Ok(r));
        }
    }

    #[test]
    fn a_cell_outside_the_grid_is_refused_with_the_cell_named() {
        let mut p = payload(RequestKind::Block);
        p.cell.col = 10;
        p.cell.row = 3;
        let err = validate(&p, Some(GridSize::new(10, 8))).unwrap_err();
        assert_eq!(err.error, Some(ErrorCode::CellOutOfGrid));
        assert!(err.message.contains("(10,3)"), "{}", err.message);
        assert!(err.message.contains("10x8"), "{}", err.message);
        // Without a known grid the wire limit applies.
        p.cell.col = 99;
        assert!(validate(&p, None).is_ok());
        p.cell.col = 100;
        assert_eq!(
            validate(&p, None).unwrap_err().error,
            Some(ErrorCode::CellOutOfGrid)
        );
    }

    #[test]
    fn unknown_kind_empty_relative_and_non_utf8_paths_are_refused() {
        let mut p = payload(RequestKind::Status);
        p.kind = 200;
        let err = validate(&p, None).unwrap_err();
        assert_eq!(err.error, Some(ErrorCode::BadRequest));
        assert!(err.message.contains("200"));

        let p = payload(RequestKind::LoadModel);
        assert_eq!(
            validate(&p, None).unwrap_err().error,
            Some(ErrorCode::PathEmpty)
        );

        let mut p = payload(RequestKind::LoadModel);
        p.path.extend_from_slice(b"models/a.json").unwrap();
        assert_eq!(
            validate(&p, None).unwrap_err().error,
            Some(ErrorCode::BadRequest)
        );

        let mut p = payload(RequestKind::LoadModel);
        p.path.extend_from_slice(b"/tmp/\xffbad").unwrap();
        let err = validate(&p, None).unwrap_err();
        assert_eq!(err.error, Some(ErrorCode::PathNotUtf8));
        assert!(err.message.contains("0xff at offset 5"), "{}", err.message);

        let mut p = payload(RequestKind::LoadModel);
        p.path.extend_from_slice(b"/tmp/a\0b").unwrap();
        assert_eq!(
            validate(&p, None).unwrap_err().error,
            Some(ErrorCode::BadRequest)
        );
    }

    #[test]
    fn a_forged_path_length_beyond_the_capacity_is_refused_without_reading_past_it() {
        let mut p = payload(RequestKind::LoadModel);
        p.path.extend_from_slice(b"/tmp/a.json").unwrap();
        crate::diag::payload::forge::path_len(&mut p, 1 << 40);
        let err = validate(&p, None).unwrap_err();
        assert_eq!(err.error, Some(ErrorCode::PathTooLong));
        assert!(
            err.message.contains(&(1u64 << 40).to_string()),
            "{}",
            err.message
        );
        // The vector's own Drop would trust the forged length; shared memory is never
        // dropped, but this heap copy is.
        crate::diag::payload::forge::path_len(&mut p, 0);
    }

    #[test]
    fn a_path_longer_than_the_wire_is_refused_by_the_encoder() {
        let mut p = boxed_default::<ControlRequestPayload>();
        let long = format!("/{}", "a".repeat(PATH_CAPACITY));
        let err = p.write(&Request::LoadModel(long)).unwrap_err();
        assert!(err.0.contains("1025 bytes"), "{}", err.0);
    }
}
