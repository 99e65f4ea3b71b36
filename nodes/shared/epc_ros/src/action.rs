//! Serving a ROS 2 action with one goal at a time, the policy every epc action uses (a robot
//! pulling a door must not be handed a second door mid-pull): a goal is validated and rejected
//! with a logged reason if malformed; a goal arriving while another executes is rejected; the
//! executing goal runs as its own task, sends feedback through a channel, and sees cancel
//! requests through a watch flag; its outcome becomes the action result. A goal is answered
//! only once the client's reply readers are discovered ([`crate::reply`]).

use std::future::Future;

use epc_msgs::RosAction;
use ros2_client::action::{AsyncActionServer, ExecutingGoalHandle, GoalEndStatus};
use tokio::sync::{mpsc, watch};

use crate::log::Logger;
use crate::node::Shutdown;
use crate::reply::ReplyGate;

/// What the executing goal sees.
pub struct GoalContext<F> {
    feedback: mpsc::Sender<F>,
    cancel: watch::Receiver<bool>,
}

impl<F> GoalContext<F> {
    /// Queue feedback for publishing (dropped if the server cannot keep up).
    pub fn feedback(&self, f: F) {
        let _ = self.feedback.try_send(f);
    }

    pub fn is_cancel_requested(&self) -> bool {
        *self.cancel.borrow()
    }

    /// Resolves when the client asks to cancel (or the node shuts down).
    pub async fn cancelled(&mut self) {
        let _ = self.cancel.wait_for(|c| *c).await;
    }
}

/// How a goal ended.
pub enum GoalOutcome<R> {
    Succeeded(R),
    Aborted(R),
    Canceled(R),
}

type Server<A> = AsyncActionServer<<A as RosAction>::Goal, <A as RosAction>::Result, <A as RosAction>::Feedback>;

/// An action server of ours: the ros2-client server and the gate its answers pass.
pub struct ActionServer<A: RosAction> {
    pub server: Server<A>,
    pub replies: ReplyGate,
}

/// An action whose goal, result and feedback can cross tasks (what serving it needs).
pub trait Servable: RosAction<Goal: Clone + Send + Sync, Result: Clone + Send + Sync, Feedback: Send + Sync> {}

impl<A> Servable for A
where
    A: RosAction,
    A::Goal: Clone + Send + Sync,
    A::Result: Clone + Send + Sync,
    A::Feedback: Send + Sync,
{
}

/// Serve `server` until shutdown. `check` validates a goal (Err = reject with that reason);
/// `execute` runs an accepted goal.
pub async fn serve<A, C, E, Fut>(server: ActionServer<A>, logger: Logger, shutdown: Shutdown, check: C, execute: E)
where
    A: Servable,
    C: Fn(&A::Goal) -> Result<(), String>,
    E: Fn(A::Goal, GoalContext<A::Feedback>) -> Fut,
    Fut: Future<Output = GoalOutcome<A::Result>> + Send + 'static,
{
    let ActionServer { server, replies } = server;
    let server = std::sync::Arc::new(server);
    loop {
        let Some((goal, executing)) = next_goal::<A, _>(&server, &replies, &logger, &shutdown, &check).await else {
            return;
        };
        let (status, result) =
            run_goal::<A, _, _>(&server, &replies, &logger, &shutdown, &execute, goal, executing.clone()).await;
        logger.info(&format!("{}: goal ended: {status:?}", A::NAME));
        // The result goes out when the client asks for it (rclpy does so right after accept);
        // waiting for that must not hold up the next goal or cancel requests.
        let (server2, logger2) = (std::sync::Arc::clone(&server), logger.clone());
        tokio::spawn(async move {
            if let Err(e) = server2.send_result_response(executing, status, result).await {
                logger2.warn(&format!("{}: cannot send result: {e:?}", A::NAME));
            }
        });
    }
}

/// Waits for a goal that passes `check` and starts executing it (answering cancel requests,
/// of which there is nothing to cancel, meanwhile); `None` at shutdown.
async fn next_goal<A, C>(
    server: &Server<A>,
    replies: &ReplyGate,
    logger: &Logger,
    shutdown: &Shutdown,
    check: &C,
) -> Option<(A::Goal, ExecutingGoalHandle<A::Goal>)>
where
    A: Servable,
    C: Fn(&A::Goal) -> Result<(), String>,
{
    let name = A::NAME;
    loop {
        let handle = tokio::select! {
            _ = shutdown.wait() => return None,
            h = server.receive_new_goal() => match h {
                Ok(h) => h,
                Err(e) => { logger.warn_throttled("action_rx", &format!("{name}: bad goal request: {e:?}")); continue; }
            },
            c = server.receive_cancel_request() => {
                if let Ok(cancel) = c {
                    replies.action_replies().await.report(logger, name);
                    let _ = server.respond_to_cancel_requests(&cancel, std::iter::empty()).await;
                }
                continue;
            }
        };
        // Answered before the client's reply readers are known, the answer would be lost.
        replies.action_replies().await.report(logger, name);
        let Some(goal) = server.get_new_goal(handle.clone()) else { continue };
        if let Err(reason) = check(&goal) {
            logger.warn(&format!("{name}: goal rejected: {reason}"));
            let _ = server.reject_goal(handle).await;
            continue;
        }
        let accepted = match server.accept_goal(handle).await {
            Ok(a) => a,
            Err(e) => {
                logger.warn(&format!("{name}: cannot accept goal: {e:?}"));
                continue;
            }
        };
        match server.start_executing_goal(accepted).await {
            Ok(x) => {
                logger.info(&format!("{name}: goal accepted"));
                return Some((goal, x));
            }
            Err(e) => logger.warn(&format!("{name}: cannot start goal: {e:?}")),
        }
    }
}

/// Runs the accepted goal as its own task: its feedback published, cancel requests for it passed
/// on (others answered with nothing cancelled), other goals rejected while it runs, shutdown
/// turned into a cancel. Returns how it ended.
async fn run_goal<A, E, Fut>(
    server: &Server<A>,
    replies: &ReplyGate,
    logger: &Logger,
    shutdown: &Shutdown,
    execute: &E,
    goal: A::Goal,
    executing: ExecutingGoalHandle<A::Goal>,
) -> (GoalEndStatus, A::Result)
where
    A: Servable,
    E: Fn(A::Goal, GoalContext<A::Feedback>) -> Fut,
    Fut: Future<Output = GoalOutcome<A::Result>> + Send + 'static,
{
    let name = A::NAME;
    let (fb_tx, mut fb_rx) = mpsc::channel::<A::Feedback>(64);
    let (cancel_tx, cancel_rx) = watch::channel(false);
    let mut task = tokio::spawn(execute(goal, GoalContext { feedback: fb_tx, cancel: cancel_rx }));
    let my_id = executing.goal_id();
    let mut stopping = false;
    let outcome = loop {
        tokio::select! {
            done = &mut task => break done,
            Some(fb) = fb_rx.recv() => {
                if let Err(e) = server.publish_feedback(executing.clone(), fb).await {
                    logger.warn_throttled("action_fb", &format!("{name}: cannot publish feedback: {e:?}"));
                }
            }
            c = server.receive_cancel_request() => match c {
                Ok(cancel) if cancel.contains_goal(&my_id) => {
                    logger.info(&format!("{name}: cancel requested"));
                    replies.action_replies().await.report(logger, name);
                    let _ = server.respond_to_cancel_requests(&cancel, std::iter::once(my_id)).await;
                    cancel_tx.send_replace(true);
                }
                Ok(cancel) => {
                    replies.action_replies().await.report(logger, name);
                    let _ = server.respond_to_cancel_requests(&cancel, std::iter::empty()).await;
                }
                Err(e) => logger.warn_throttled("action_cancel", &format!("{name}: bad cancel request: {e:?}")),
            },
            h = server.receive_new_goal() => if let Ok(h) = h {
                logger.warn(&format!("{name}: goal rejected: another goal is executing"));
                replies.action_replies().await.report(logger, name);
                let _ = server.reject_goal(h).await;
            },
            _ = shutdown.wait(), if !stopping => { stopping = true; cancel_tx.send_replace(true); }
        }
    };
    // Publish the feedback still queued, then the result.
    while let Ok(fb) = fb_rx.try_recv() {
        let _ = server.publish_feedback(executing.clone(), fb).await;
    }
    match outcome {
        Ok(GoalOutcome::Succeeded(r)) => (GoalEndStatus::Succeeded, r),
        Ok(GoalOutcome::Aborted(r)) => (GoalEndStatus::Aborted, r),
        Ok(GoalOutcome::Canceled(r)) => (GoalEndStatus::Canceled, r),
        Err(e) => {
            logger.error(&format!("{name}: goal task failed: {e}"));
            (GoalEndStatus::Aborted, A::Result::default())
        }
    }
}
