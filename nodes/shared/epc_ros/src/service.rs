//! Serving a ROS 2 service: receive, handle, respond, forever, with rate-limited reports of
//! malformed requests and failed responses. One loop for every service of the project. Each
//! response waits until the client's reply reader is discovered ([`crate::reply`]).

use std::future::Future;

use epc_msgs::RosService;
use ros2_client::Server;

use crate::log::Logger;
use crate::reply::ReplyGate;

/// A service server of ours: the ros2-client server and the gate its replies pass.
pub struct ServiceServer<S: RosService> {
    pub server: Server<S::Request, S::Response>,
    pub replies: ReplyGate,
}

/// Answer every request of `server` with `handler` (requests are handled one at a time, in
/// arrival order). `name` is used in log lines.
pub async fn serve<S, H, Fut>(server: ServiceServer<S>, logger: Logger, name: String, mut handler: H)
where
    S: RosService,
    S::Request: Clone,
    H: FnMut(S::Request) -> Fut,
    Fut: Future<Output = S::Response>,
{
    let ServiceServer { server, replies } = server;
    loop {
        match server.async_receive_request().await {
            Ok((id, request)) => {
                let response = handler(request).await;
                replies.service_reply(&id).await.report(&logger, &name);
                if let Err(e) = server.async_send_response(id, response).await {
                    logger.warn_throttled(&format!("{name}_tx"), &format!("{name}: cannot respond: {e:?}"));
                }
            }
            Err(e) => logger.warn_throttled(&format!("{name}_rx"), &format!("{name}: bad request: {e:?}")),
        }
    }
}
